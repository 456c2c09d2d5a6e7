# Policy library for six-rod; indices 0-based, SI units.
schema_version: 1
robot: six-rod
robot_hash: 2164cfe7f7373a48
policies:
- step_type: CO
  base: [0, 10, 5]
  axis: [10, 5]
  landing: [5, 10, 7]
  heuristic: -0.009152802
  energy: 10.653840211
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 1.0e-06
  evaluations: 91
  seconds: 0.071797
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-10: 0.2
    1-6: 0.2
    1-7: 0.2
    1-10: 0.2
  lengths: [0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3,
    0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
- step_type: CO
  base: [2, 9, 4]
  axis: [9, 4]
  landing: [4, 9, 6]
  heuristic: -0.049268878
  energy: 33.342716328
  method: mgmc
  settings:
    generations: 30
    samples: 500
    delta: 0.01
    seed: 0
    tol: 1.0e-06
    energy_weight: 0.0
    h_target: null
    workers: 2
  evaluations: 15000
  seconds: 2.990582
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-5: 0.299216287
    0-10: 0.252392416
    1-6: 0.224840807
    1-7: 0.294558884
    1-10: 0.209379878
    2-4: 0.291419536
    2-9: 0.2
    2-11: 0.299555667
    3-6: 0.203083647
    3-7: 0.200610394
    3-9: 0.2
    3-11: 0.2
    4-8: 0.257555469
    5-11: 0.200340744
    6-8: 0.2
    7-10: 0.200064084
  lengths: [0.2, 0.299216287, 0.3, 0.252392416, 0.224840807, 0.294558884, 0.3, 0.209379878, 0.291419536,
    0.3, 0.2, 0.299555667, 0.203083647, 0.200610394, 0.2, 0.2, 0.257555469, 0.3, 0.3, 0.200340744, 0.2,
    0.3, 0.200064084, 0.3]
- step_type: OC
  base: [5, 10, 7]
  axis: [10, 7]
  landing: [1, 7, 10]
  heuristic: -0.021007764
  energy: 3.595037964
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 1.0e-06
  evaluations: 48
  seconds: 0.020535
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-10: 0.2
    7-11: 0.2
  lengths: [0.3, 0.3, 0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3,
    0.3, 0.3, 0.3, 0.3, 0.3, 0.2]
- step_type: OC
  base: [0, 5, 2]
  axis: [0, 5]
  landing: [0, 10, 5]
  heuristic: -0.124446145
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
    workers: 2
  evaluations: 15000
  seconds: 2.92497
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
- step_type: OO
  base: [4, 9, 6]
  axis: [6, 4]
  landing: [4, 6, 8]
  heuristic: -0.009543824
  energy: 16.082062508
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 1.0e-06
  evaluations: 148
  seconds: 0.066695
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-5: 0.2
    0-8: 0.2
    1-8: 0.2
    2-4: 0.2
    3-6: 0.2
    4-9: 0.2
    6-9: 0.2
  lengths: [0.3, 0.2, 0.2, 0.3, 0.3, 0.3, 0.2, 0.3, 0.2, 0.3, 0.3, 0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.2,
    0.3, 0.3, 0.3, 0.2, 0.3, 0.3]
- step_type: OO
  base: [3, 9, 11]
  axis: [9, 11]
  landing: [2, 11, 9]
  heuristic: -0.020723324
  energy: 30.593879089
  method: mgmc
  settings:
    generations: 30
    samples: 500
    delta: 0.01
    seed: 0
    tol: 1.0e-06
    energy_weight: 0.0
    h_target: null
    workers: 2
  evaluations: 15000
  seconds: 2.82446
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.289445021
    0-10: 0.237287714
    1-6: 0.204439927
    1-10: 0.294641811
    2-4: 0.20072139
    2-5: 0.2
    2-9: 0.250478246
    2-11: 0.212685967
    3-9: 0.2
    3-11: 0.2
    4-8: 0.202641226
    4-9: 0.293682365
    5-10: 0.2
    5-11: 0.296449039
    6-9: 0.2
    7-11: 0.2
  lengths: [0.289445021, 0.3, 0.3, 0.237287714, 0.204439927, 0.3, 0.3, 0.294641811, 0.20072139, 0.2, 0.250478246,
    0.212685967, 0.3, 0.3, 0.2, 0.2, 0.202641226, 0.293682365, 0.2, 0.296449039, 0.3, 0.2, 0.3, 0.2]
