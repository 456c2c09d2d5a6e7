# Policy library for six-rod; indices 0-based, SI units.
schema_version: 1
robot: six-rod
robot_hash: 2164cfe7f7373a48
policies:
- step_type: CO
  base: [2, 5, 11]
  axis: [5, 11]
  landing: [5, 7, 11]
  heuristic: -0.009152801
  energy: 10.653840211
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
  evaluations: 91
  seconds: 0.058673
  status: feasible
  broken: []
  jammed: {}
  actuated:
    2-11: 0.2
    3-6: 0.2
    3-7: 0.2
    3-11: 0.2
  lengths: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3, 0.2, 0.3, 0.3,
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
    init: uniform
  evaluations: 15000
  seconds: 3.862015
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
- step_type: CO
  base: [2, 5, 11]
  axis: [5, 11]
  landing: [5, 7, 11]
  heuristic: -0.011613262
  energy: 10.119550284
  method: mgmc
  settings:
    generations: 30
    samples: 500
    delta: 0.01
    seed: 0
    tol: 1.0e-06
    energy_weight: 0.0
    h_target: -0.011441001735505874
    workers: 2
    init: greedy
  evaluations: 15000
  seconds: 2.552336
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-5: 0.254336701
    0-8: 0.276560088
    1-7: 0.294585674
    1-8: 0.299933485
    2-11: 0.2
    3-6: 0.2
    3-7: 0.236299335
    3-9: 0.29768331
    3-11: 0.238962328
    5-10: 0.297647143
    7-10: 0.239650251
  lengths: [0.3, 0.254336701, 0.276560088, 0.3, 0.3, 0.294585674, 0.299933485, 0.3, 0.3, 0.3, 0.3, 0.2,
    0.2, 0.236299335, 0.29768331, 0.238962328, 0.3, 0.3, 0.297647143, 0.3, 0.3, 0.3, 0.239650251, 0.3]
- step_type: OC
  base: [4, 6, 8]
  axis: [8, 4]
  landing: [0, 4, 8]
  heuristic: -0.021007764
  energy: 3.595037964
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
  evaluations: 48
  seconds: 0.025401
  status: feasible
  broken: []
  jammed: {}
  actuated:
    1-8: 0.2
    4-9: 0.2
  lengths: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.2,
    0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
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
    init: uniform
  evaluations: 15000
  seconds: 2.431771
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
  base: [4, 6, 8]
  axis: [8, 4]
  landing: [0, 4, 8]
  heuristic: -0.0274203
  energy: 4.423033327
  method: mgmc
  settings:
    generations: 30
    samples: 500
    delta: 0.01
    seed: 0
    tol: 1.0e-06
    energy_weight: 0.0
    h_target: -0.026259704894333828
    workers: 2
    init: greedy
  evaluations: 15000
  seconds: 2.348001
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-5: 0.298637285
    1-8: 0.208302901
    2-4: 0.299258285
    2-9: 0.292371369
    3-6: 0.298130174
    3-9: 0.295840802
    4-9: 0.200712223
    6-8: 0.258539701
    7-10: 0.299135415
  lengths: [0.3, 0.298637285, 0.3, 0.3, 0.3, 0.3, 0.208302901, 0.3, 0.299258285, 0.3, 0.292371369, 0.3,
    0.298130174, 0.3, 0.295840802, 0.3, 0.3, 0.200712223, 0.3, 0.3, 0.258539701, 0.3, 0.299135415, 0.3]
- step_type: OO
  base: [0, 2, 4]
  axis: [0, 2]
  landing: [0, 5, 2]
  heuristic: -0.009543824
  energy: 16.082062508
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
  evaluations: 148
  seconds: 0.071889
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-8: 0.2
    2-4: 0.2
    2-9: 0.2
    3-11: 0.2
    5-10: 0.2
    5-11: 0.2
  lengths: [0.2, 0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.2, 0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.2, 0.3, 0.3,
    0.2, 0.2, 0.3, 0.3, 0.3, 0.3]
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
    init: uniform
  evaluations: 15000
  seconds: 2.258033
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
- step_type: OO
  base: [0, 2, 4]
  axis: [0, 2]
  landing: [0, 5, 2]
  heuristic: -0.011950828
  energy: 18.273163715
  method: mgmc
  settings:
    generations: 30
    samples: 500
    delta: 0.01
    seed: 0
    tol: 1.0e-06
    energy_weight: 0.0
    h_target: -0.011929780242454205
    workers: 2
    init: greedy
  evaluations: 15000
  seconds: 2.303649
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-5: 0.294978699
    0-8: 0.200221802
    0-10: 0.298972904
    1-7: 0.298514422
    1-10: 0.246299737
    2-4: 0.2
    2-9: 0.2
    3-7: 0.281024872
    3-11: 0.211156888
    4-8: 0.29959022
    5-10: 0.2
    5-11: 0.206173945
    6-8: 0.276712894
    6-9: 0.292012817
  lengths: [0.2, 0.294978699, 0.200221802, 0.298972904, 0.3, 0.298514422, 0.3, 0.246299737, 0.2, 0.3,
    0.2, 0.3, 0.3, 0.281024872, 0.3, 0.211156888, 0.29959022, 0.3, 0.2, 0.206173945, 0.276712894, 0.292012817,
    0.3, 0.3]
