# Policy library for six-rod; indices 0-based, SI units.
schema_version: 1
robot: six-rod
robot_hash: 2164cfe7f7373a48
policies:
- step_type: CO
  base: [3, 6, 9]
  axis: [6, 9]
  landing: [4, 9, 6]
  heuristic: -0.009152803
  robust_heuristic: 0.006872974
  dynamic_success: 0.75
  energy: 10.653840211
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
    margin: 0.005
  evaluations: 91
  seconds: 0.143504
  status: feasible
  broken: []
  jammed: {}
  actuated:
    2-4: 0.2
    2-5: 0.2
    2-9: 0.2
    3-9: 0.2
  lengths: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3, 0.3, 0.3, 0.2, 0.3, 0.3, 0.3,
    0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
- step_type: CO
  base: [2, 9, 4]
  axis: [9, 4]
  landing: [4, 9, 6]
  heuristic: -0.049268878
  robust_heuristic: -0.030845017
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
    margin: 0.0
    workers: 2
    init: uniform
  evaluations: 15000
  seconds: 8.248187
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
  base: [0, 4, 8]
  axis: [8, 0]
  landing: [0, 8, 10]
  heuristic: -0.011736128
  robust_heuristic: 0.00371676
  energy: 10.808737977
  method: mgmc
  settings:
    generations: 30
    samples: 500
    delta: 0.01
    seed: 0
    tol: 1.0e-06
    energy_weight: 0.0
    h_target: -0.011441001734391627
    margin: 0.0
    workers: 2
    init: greedy
  evaluations: 15000
  seconds: 9.775237
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-5: 0.217906908
    0-8: 0.299994044
    0-10: 0.29992671
    1-10: 0.280570451
    2-4: 0.296364203
    2-5: 0.293273906
    2-9: 0.291055092
    3-6: 0.295249789
    3-11: 0.293112113
    5-10: 0.217606153
    5-11: 0.208261987
    6-8: 0.246422011
    7-10: 0.292622328
  lengths: [0.2, 0.217906908, 0.299994044, 0.29992671, 0.3, 0.3, 0.3, 0.280570451, 0.296364203, 0.293273906,
    0.291055092, 0.3, 0.295249789, 0.3, 0.3, 0.293112113, 0.3, 0.3, 0.217606153, 0.208261987, 0.246422011,
    0.3, 0.292622328, 0.3]
- step_type: CO
  base: [0, 4, 8]
  axis: [8, 0]
  landing: [0, 8, 10]
  heuristic: -0.021948984
  robust_heuristic: -0.00472876
  energy: 13.003491611
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
    robust:
      stiffness: 0.1
      rod_length: 0.01
      node_mass: 0.1
      payload_offset: 0.005
      actuator: 0.001
      wire_step: 1.0e-05
      samples: 16
      seed: 0
      quantile: 1.0
  evaluations: 111
  seconds: 0.171239
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-5: 0.2
    1-10: 0.2
    5-10: 0.2
    5-11: 0.2
  lengths: [0.2, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3,
    0.2, 0.2, 0.3, 0.3, 0.3, 0.3]
- step_type: CO
  base: [2, 9, 4]
  axis: [9, 4]
  landing: [4, 9, 6]
  heuristic: -0.052096874
  robust_heuristic: -0.0339859
  energy: 33.383992466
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
    robust:
      stiffness: 0.1
      rod_length: 0.01
      node_mass: 0.1
      payload_offset: 0.005
      actuator: 0.001
      wire_step: 1.0e-05
      samples: 16
      seed: 0
      quantile: 1.0
      top: 8
    workers: 2
    init: uniform
  evaluations: 15000
  seconds: 11.184949
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-5: 0.29334416
    0-10: 0.213764519
    1-6: 0.244126137
    1-7: 0.295606918
    1-10: 0.2
    2-4: 0.298812314
    2-9: 0.2
    3-6: 0.2
    3-7: 0.2
    3-9: 0.201697645
    3-11: 0.203677565
    4-8: 0.288978132
    4-9: 0.299256383
    5-11: 0.2
    6-8: 0.20137777
    7-10: 0.209428926
  lengths: [0.2, 0.29334416, 0.3, 0.213764519, 0.244126137, 0.295606918, 0.3, 0.2, 0.298812314, 0.3, 0.2,
    0.3, 0.2, 0.2, 0.201697645, 0.203677565, 0.288978132, 0.299256383, 0.3, 0.2, 0.20137777, 0.3, 0.209428926,
    0.3]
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
- step_type: OC
  base: [0, 5, 2]
  axis: [0, 5]
  landing: [0, 10, 5]
  heuristic: -0.021007764
  robust_heuristic: -0.009056722
  dynamic_success: 1.0
  energy: 3.595037964
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
    margin: 0.005
  evaluations: 48
  seconds: 0.074406
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    5-11: 0.2
  lengths: [0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3,
    0.3, 0.2, 0.3, 0.3, 0.3, 0.3]
- step_type: OC
  base: [0, 5, 2]
  axis: [0, 5]
  landing: [0, 10, 5]
  heuristic: -0.124699599
  robust_heuristic: inf
  dynamic_success: 1.0
  energy: 36.732969468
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
    robust:
      stiffness: 0.1
      rod_length: 0.01
      node_mass: 0.1
      payload_offset: 0.005
      actuator: 0.001
      wire_step: 1.0e-05
      samples: 16
      seed: 0
      quantile: 1.0
      top: 8
    workers: 2
    init: uniform
  evaluations: 15000
  seconds: 10.830148
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-5: 0.2
    1-6: 0.299725233
    1-7: 0.299405323
    1-8: 0.241444658
    1-10: 0.2
    2-4: 0.296937356
    2-5: 0.2
    3-6: 0.200161343
    3-7: 0.214937615
    3-9: 0.200749641
    3-11: 0.21153822
    4-8: 0.258886084
    4-9: 0.203605821
    5-10: 0.284977063
    5-11: 0.2
    6-8: 0.201508445
    6-9: 0.299932879
    7-10: 0.26376206
    7-11: 0.293577306
  lengths: [0.2, 0.2, 0.3, 0.3, 0.299725233, 0.299405323, 0.241444658, 0.2, 0.296937356, 0.2, 0.3, 0.3,
    0.200161343, 0.214937615, 0.200749641, 0.21153822, 0.258886084, 0.203605821, 0.284977063, 0.2, 0.201508445,
    0.299932879, 0.26376206, 0.293577306]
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
- step_type: OO
  base: [3, 9, 11]
  axis: [9, 11]
  landing: [2, 11, 9]
  heuristic: -0.019827534
  robust_heuristic: -0.007113464
  dynamic_success: 1.0
  energy: 18.733339321
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
    margin: 0.01
  evaluations: 165
  seconds: 0.240431
  status: feasible
  broken: []
  jammed: {}
  actuated:
    2-4: 0.2
    2-5: 0.2
    3-9: 0.2
    3-11: 0.2
    4-8: 0.2
    5-10: 0.2
    6-9: 0.2
    7-11: 0.2
  lengths: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.2, 0.2, 0.3, 0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3,
    0.2, 0.3, 0.3, 0.2, 0.3, 0.2]
- step_type: OO
  base: [0, 2, 4]
  axis: [0, 2]
  landing: [0, 5, 2]
  heuristic: -0.012627524
  robust_heuristic: 0.000365108
  dynamic_success: 1.0
  energy: 17.639230603
  method: mgmc
  settings:
    generations: 30
    samples: 500
    delta: 0.01
    seed: 0
    tol: 1.0e-06
    energy_weight: 0.0
    h_target: -0.011929780242168153
    margin: 0.0
    workers: 2
    init: greedy
  evaluations: 15000
  seconds: 11.017347
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-5: 0.299533069
    0-8: 0.2
    1-8: 0.29757864
    1-10: 0.220550504
    2-4: 0.2
    2-5: 0.295937838
    2-9: 0.2
    3-11: 0.232671861
    5-10: 0.2
    5-11: 0.204910133
    6-8: 0.294130272
    6-9: 0.290838429
    7-11: 0.297574281
  lengths: [0.2, 0.299533069, 0.2, 0.3, 0.3, 0.3, 0.29757864, 0.220550504, 0.2, 0.295937838, 0.2, 0.3,
    0.3, 0.3, 0.3, 0.232671861, 0.3, 0.3, 0.2, 0.204910133, 0.294130272, 0.290838429, 0.3, 0.297574281]
- step_type: OO
  base: [0, 2, 4]
  axis: [0, 2]
  landing: [0, 5, 2]
  heuristic: -0.009543824
  robust_heuristic: 0.003513379
  dynamic_success: 1.0
  energy: 16.082062508
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
  evaluations: 148
  seconds: 0.107927
  status: feasible
  broken: []
  jammed: {}
  actuated:
    0-4: 0.2
    0-8: 0.2
    1-10: 0.2
    2-4: 0.2
    2-9: 0.2
    5-10: 0.2
    5-11: 0.2
  lengths: [0.2, 0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.2, 0.2, 0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3,
    0.2, 0.2, 0.3, 0.3, 0.3, 0.3]
- step_type: OO
  base: [3, 9, 11]
  axis: [9, 11]
  landing: [2, 11, 9]
  heuristic: -0.009543824
  robust_heuristic: 0.00351662
  dynamic_success: 1.0
  energy: 16.082062508
  method: greedy
  settings:
    levels: 2
    max_evaluations: 20000
    time_budget: null
    symmetric: false
    tol: 0.0001
    margin: 0.005
  evaluations: 148
  seconds: 0.20656
  status: feasible
  broken: []
  jammed: {}
  actuated:
    2-4: 0.2
    2-5: 0.2
    3-9: 0.2
    3-11: 0.2
    4-8: 0.2
    6-9: 0.2
    7-11: 0.2
  lengths: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.2, 0.2, 0.3, 0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3,
    0.3, 0.3, 0.3, 0.2, 0.3, 0.2]
