# Policy library for six-rod; indices 0-based, SI units.
schema_version: 1
robot: six-rod
robot_hash: 2164cfe7f7373a48
policies:
- step_type: CO
  base: [0, 10, 5]
  axis: [0, 10]
  landing: [0, 8, 10]
  heuristic: -0.043326929
  robust_heuristic: -0.025024615
  dynamic_success: 1.0
  energy: 44.511689764
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
    hold: 0.07
  evaluations: 246
  seconds: 7.62923
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-5: 0.2
    1-8: 0.2
    1-10: 0.2
    2-4: 0.2
    2-5: 0.2
    2-11: 0.2
    3-6: 0.2
    3-7: 0.2
    3-9: 0.2
    4-8: 0.2
    4-9: 0.2
    6-8: 0.2
    7-10: 0.2
  lengths: [0.2, 0.2, 0.3, 0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.2, 0.3, 0.2, 0.2, 0.2, 0.2, 0.3, 0.2, 0.2,
    0.3, 0.3, 0.2, 0.3, 0.2, 0.3]
- step_type: CO
  base: [0, 10, 5]
  axis: [0, 10]
  landing: [0, 8, 10]
  heuristic: -0.032853195
  robust_heuristic: -0.014299404
  dynamic_success: 1.0
  energy: 44.771760774
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
    hold: 0.08
  evaluations: 617
  seconds: 26.441091
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-5: 0.2
    1-6: 0.2
    1-8: 0.2
    2-4: 0.2
    2-5: 0.2
    2-11: 0.2
    3-7: 0.2
    3-9: 0.2
    4-8: 0.2
    4-9: 0.2
    5-10: 0.2
    6-8: 0.2
    7-10: 0.2
  lengths: [0.2, 0.2, 0.3, 0.3, 0.2, 0.3, 0.2, 0.3, 0.2, 0.2, 0.3, 0.2, 0.3, 0.2, 0.2, 0.3, 0.2, 0.2,
    0.2, 0.3, 0.2, 0.3, 0.2, 0.3]
- step_type: OC
  base: [0, 5, 2]
  axis: [0, 5]
  landing: [0, 10, 5]
  heuristic: -0.124446145
  robust_heuristic: -0.109566989
  dynamic_success: 1.0
  energy: 33.656023739
  method: mgmc
  settings:
    generations: 30
    samples: 500
    delta: 0.01
    seed: 0
    tol: 1.0e-06
    energy_weight: 0.0
    h_target: null
    margin: 0.0
    workers: 2
    init: uniform
  evaluations: 15000
  seconds: 9.286096
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-5: 0.2
    1-8: 0.247140961
    1-10: 0.2
    2-5: 0.201463976
    2-9: 0.296345984
    3-6: 0.213308242
    3-7: 0.220817822
    3-9: 0.2
    3-11: 0.218247823
    4-8: 0.264414503
    4-9: 0.202657678
    5-10: 0.290346844
    5-11: 0.2
    6-8: 0.203386358
    7-10: 0.283672444
    7-11: 0.299128241
  lengths: [0.2, 0.2, 0.3, 0.3, 0.3, 0.3, 0.247140961, 0.2, 0.3, 0.201463976, 0.296345984, 0.3, 0.213308242,
    0.220817822, 0.2, 0.218247823, 0.264414503, 0.202657678, 0.290346844, 0.2, 0.203386358, 0.3, 0.283672444,
    0.299128241]
- step_type: OC
  base: [5, 7, 11]
  axis: [7, 11]
  landing: [3, 11, 7]
  heuristic: -0.026310926
  robust_heuristic: -0.014008194
  dynamic_success: 1.0
  energy: 4.308509042
  method: mgmc
  settings:
    generations: 30
    samples: 500
    delta: 0.01
    seed: 0
    tol: 1.0e-06
    energy_weight: 0.0
    h_target: -0.026259704893720707
    margin: 0.0
    workers: 2
    init: greedy
  evaluations: 15000
  seconds: 10.38673
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-10: 0.289733057
    1-6: 0.298461539
    2-5: 0.298967821
    2-9: 0.293876659
    2-11: 0.201497042
    3-6: 0.299357154
    4-9: 0.29782272
    5-11: 0.27972954
    7-10: 0.200399954
  lengths: [0.3, 0.3, 0.3, 0.289733057, 0.298461539, 0.3, 0.3, 0.3, 0.3, 0.298967821, 0.293876659, 0.201497042,
    0.299357154, 0.3, 0.3, 0.3, 0.3, 0.29782272, 0.3, 0.27972954, 0.3, 0.3, 0.200399954, 0.3]
- step_type: OC
  base: [5, 7, 11]
  axis: [7, 11]
  landing: [3, 11, 7]
  heuristic: -0.021007764
  robust_heuristic: -0.009056994
  dynamic_success: 1.0
  energy: 3.595037964
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
  evaluations: 48
  seconds: 0.020853
  status: feasible
  broken: []
  jammed: {}
  actuated:
    2-11: 0.2
    7-10: 0.2
  lengths: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3,
    0.3, 0.3, 0.3, 0.3, 0.2, 0.3]
- step_type: OO
  base: [0, 5, 2]
  axis: [2, 0]
  landing: [0, 2, 4]
  heuristic: -0.023310553
  robust_heuristic: -0.010417095
  dynamic_success: 1.0
  energy: 27.848582255
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
    hold: 0.08
  evaluations: 20000
  seconds: 628.687417
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-5: 0.2
    0-10: 0.2
    1-8: 0.2
    2-5: 0.2
    2-11: 0.2
    3-6: 0.2
    3-9: 0.2
    4-8: 0.2
    4-9: 0.2
    7-10: 0.2
    7-11: 0.2
  lengths: [0.3, 0.2, 0.3, 0.2, 0.3, 0.3, 0.2, 0.3, 0.3, 0.2, 0.3, 0.2, 0.2, 0.3, 0.2, 0.3, 0.2, 0.2,
    0.3, 0.3, 0.3, 0.3, 0.2, 0.2]
- step_type: OO
  base: [0, 5, 2]
  axis: [2, 0]
  landing: [0, 2, 4]
  heuristic: -0.021651164
  robust_heuristic: -0.008877889
  dynamic_success: 1.0
  energy: 21.416302359
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
    margin: 0.02
  evaluations: 181
  seconds: 1.272671
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-5: 0.2
    0-10: 0.2
    1-8: 0.2
    2-5: 0.2
    2-11: 0.2
    3-9: 0.2
    4-8: 0.2
    4-9: 0.2
    7-11: 0.2
  lengths: [0.3, 0.2, 0.3, 0.2, 0.3, 0.3, 0.2, 0.3, 0.3, 0.2, 0.3, 0.2, 0.3, 0.3, 0.2, 0.3, 0.2, 0.2,
    0.3, 0.3, 0.3, 0.3, 0.3, 0.2]
- step_type: OO
  base: [3, 9, 11]
  axis: [9, 11]
  landing: [2, 11, 9]
  heuristic: -0.021651164
  robust_heuristic: -0.008877889
  dynamic_success: 1.0
  energy: 21.416302359
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
    margin: 0.02
  evaluations: 181
  seconds: 0.279142
  status: feasible
  broken: []
  jammed: {}
  actuated:
    1-6: 0.2
    2-4: 0.2
    2-5: 0.2
    3-9: 0.2
    3-11: 0.2
    4-8: 0.2
    5-10: 0.2
    6-9: 0.2
    7-11: 0.2
  lengths: [0.3, 0.3, 0.3, 0.3, 0.2, 0.3, 0.3, 0.3, 0.2, 0.2, 0.3, 0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3,
    0.2, 0.3, 0.3, 0.2, 0.3, 0.2]
