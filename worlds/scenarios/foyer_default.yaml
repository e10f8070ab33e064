# Default scenario of scripts/navigate: the foyer, one box, a group of two, one walker.

name: foyer_default
map: foyer
seed: 42
time_limit: 90.0
start: [9.0, 9.0, 0.0]
goal: [20.5, 16.6]
obstacles:
  - {type: box, center: [14.2, 9.0], size: [0.6, 0.6, 0.6], yaw: 0.0}
people:
  - {start: [12.5, 12.8], static: true, group: 0}
  - {start: [13.2, 12.8], static: true, group: 0}
  - {start: [17.0, 8.0], waypoints: [[17.0, 13.5], [17.0, 8.0]], speed: 1.0, loop: true}
