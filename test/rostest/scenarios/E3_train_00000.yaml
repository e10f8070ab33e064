name: E3_train_00000
suite: E3
map: foyer
seed: 0
time_limit: 90.0
start: [8.961, 4.037, -2.742]
goal: [14.229, 10.884]
obstacles:
  - {type: cylinder, center: [9.951, 5.963], radius: 0.293, height: 0.701}
  - {type: cylinder, center: [13.342, 8.116], radius: 0.286, height: 0.61}
  - {type: box, center: [12.059, 8.876], size: [0.63, 0.526, 0.642], yaw: 1.03}
  - {type: box, center: [13.912, 9.341], size: [0.631, 0.722, 0.71], yaw: 0.932}
  - {type: box, center: [9.612, 7.455], size: [0.598, 0.629, 0.517], yaw: 1.096}
  - {type: cylinder, center: [13.043, 9.951], radius: 0.273, height: 0.632}
people:
  - {start: [16.567, 9.063], static: true, group: 0}
  - {start: [17.235, 9.438], static: true, group: 0}
  - {start: [12.799, 8.871], static: true, group: 1}
  - {start: [15.219, 6.598], waypoints: [[10.541, 6.982], [16.737, 6.473]], speed: 0.92, loop: true}
  - {start: [15.512, 10.135], waypoints: [[14.043, 8.037], [15.964, 10.781]], speed: 1.17, loop: true}
