name: E5_test_00001
suite: E5
map: foyer
seed: 100001
time_limit: 90.0
start: [4.123, 6.595, -1.912]
goal: [19.375, 18.88]
obstacles:
  - {type: box, center: [10.065, 9.994], size: [0.64, 0.578, 0.645], yaw: -1.185}
people:
  - {start: [10.054, 12.656], static: true, group: 0}
  - {start: [13.407, 12.421], waypoints: [[10.351, 15.601], [13.724, 12.091]], speed: 1.37, loop: true}
