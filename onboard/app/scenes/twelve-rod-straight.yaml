# The twelve-rod rolls straight ahead with PD and DP steps.
robot: twelve-rod
goal: [4.0, 0.0]
steps: 10
ground: flat
