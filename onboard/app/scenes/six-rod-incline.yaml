# The six-rod on a 5-degree slope rising toward +x: gravity now projects off the ground normal.
robot: six-rod
goal: [3.0, 0.0]
steps: 4
ground: {incline_deg: 5, direction_deg: 0}
