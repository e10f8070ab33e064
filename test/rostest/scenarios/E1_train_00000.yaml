name: E1_train_00000
suite: E1
map: foyer
seed: 0
time_limit: 90.0
start: [20.473, 17.054, -0.269]
goal: [16.668, 1.569]
obstacles:
  - {type: box, center: [21.337, 14.661], size: [0.687, 0.692, 0.553], yaw: 0.889}
  - {type: cylinder, center: [19.349, 10.66], radius: 0.309, height: 0.734}
  - {type: box, center: [19.883, 14.898], size: [0.562, 0.715, 0.57], yaw: -1.299}
  - {type: cylinder, center: [21.296, 13.578], radius: 0.28, height: 0.719}
  - {type: cylinder, center: [18.851, 9.483], radius: 0.284, height: 0.624}
  - {type: cylinder, center: [20.02, 8.03], radius: 0.362, height: 0.679}
  - {type: cylinder, center: [18.67, 7.532], radius: 0.266, height: 0.549}
  - {type: cylinder, center: [19.221, 12.629], radius: 0.291, height: 0.609}
people: []
