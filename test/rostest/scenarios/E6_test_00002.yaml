name: E6_test_00002
suite: E6
map: foyer
seed: 100002
time_limit: 90.0
start: [4.572, 7.06, -2.559]
goal: [20.472, 1.147]
obstacles:
  - {type: cylinder, center: [19.664, 3.661], radius: 0.282, height: 0.543}
  - {type: box, center: [6.32, 6.993], size: [0.564, 0.55, 0.583], yaw: 0.119}
  - {type: cylinder, center: [11.771, 7.804], radius: 0.278, height: 0.516}
  - {type: cylinder, center: [16.988, 3.814], radius: 0.313, height: 0.577}
  - {type: box, center: [16.315, 5.772], size: [0.612, 0.508, 0.63], yaw: 0.962}
  - {type: cylinder, center: [7.788, 6.826], radius: 0.333, height: 0.504}
  - {type: box, center: [15.592, 3.986], size: [0.544, 0.558, 0.709], yaw: 1.465}
  - {type: box, center: [10.45, 7.556], size: [0.528, 0.519, 0.516], yaw: -0.257}
people:
  - {start: [9.84, 4.946], static: true, group: 0}
  - {start: [10.134, 5.79], static: true, group: 0}
  - {start: [9.257, 5.622], static: true, group: 0}
  - {start: [16.155, 2.424], waypoints: [[16.398, 4.934], [16.018, 1.013]], speed: 0.97, loop: true}
  - {start: [9.176, 7.236], waypoints: [[11.549, 11.368], [8.137, 5.426]], speed: 1.46, loop: true}
  - {start: [12.837, 3.444], waypoints: [[11.543, 6.998], [13.24, 2.338]], speed: 1.02, loop: true}
