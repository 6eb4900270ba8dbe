# yaml-language-server: $schema=../../missions/mission.schema.json
#
# swarm: the bundled harvest's forager, sixty times over, with a can each (docs/viewing.md,
# "A crowd"). Each forager runs the hand-drawn FSA day: search until it holds a can, carry it
# home, drop it, search again. Past 12 agents, `ethogram run` sums the crowd up and the
# recording labels, and gives timeline lanes to, the first 6 only.
#
#   ethogram run docs/examples/swarm.yaml --seed 1
mission: swarm
description: 60 foragers search the field for 60 cans and carry them home, each on its own.
ticks: 600
seed: 1

world:
  size: [75, 75]
  dt: 0.1
  places:
    home: [4, 4]
  obstacles:
    field: {region: [[8, 8], [73, 73]], coverage: 0.04, radius: [0.5, 1.2]}
  objects:
    cans: {class: can, count: 60, region: [[8, 8], [73, 73]], deliver_to: home, deliver_radius: 2.0}

agents:
  f0: &forager {class: robot, radius: 0.4, max_speed: 1.2, sensor: {range: 10}, fsa: day, start: [18.8, 9.3], heading: 202}
  f1: {<<: *forager, start: [36.0, 8.4], heading: 10}
  f2: {<<: *forager, start: [30.5, 67.2], heading: 30}
  f3: {<<: *forager, start: [17.8, 40.1], heading: 141}
  f4: {<<: *forager, start: [57.4, 60.7], heading: 134}
  f5: {<<: *forager, start: [17.2, 67.9], heading: 328}
  f6: {<<: *forager, start: [59.3, 58.8], heading: 99}
  f7: {<<: *forager, start: [13.7, 22.6], heading: 190}
  f8: {<<: *forager, start: [8.2, 45.0], heading: 343}
  f9: {<<: *forager, start: [29.5, 19.7], heading: 126}
  f10: {<<: *forager, start: [35.6, 8.3], heading: 280}
  f11: {<<: *forager, start: [61.7, 2.5], heading: 149}
  f12: {<<: *forager, start: [42.6, 64.6], heading: 260}
  f13: {<<: *forager, start: [15.9, 32.1], heading: 147}
  f14: {<<: *forager, start: [32.6, 13.5], heading: 156}
  f15: {<<: *forager, start: [20.4, 58.6], heading: 41}
  f16: {<<: *forager, start: [5.3, 46.5], heading: 143}
  f17: {<<: *forager, start: [38.8, 48.0], heading: 358}
  f18: {<<: *forager, start: [26.3, 72.8], heading: 100}
  f19: {<<: *forager, start: [6.7, 66.9], heading: 325}
  f20: {<<: *forager, start: [46.9, 21.6], heading: 182}
  f21: {<<: *forager, start: [33.0, 43.8], heading: 324}
  f22: {<<: *forager, start: [41.7, 66.2], heading: 51}
  f23: {<<: *forager, start: [61.6, 52.3], heading: 142}
  f24: {<<: *forager, start: [56.3, 45.7], heading: 121}
  f25: {<<: *forager, start: [10.7, 68.4], heading: 148}
  f26: {<<: *forager, start: [34.6, 5.0], heading: 357}
  f27: {<<: *forager, start: [7.9, 70.5], heading: 146}
  f28: {<<: *forager, start: [54.2, 70.2], heading: 9}
  f29: {<<: *forager, start: [24.9, 24.8], heading: 78}
  f30: {<<: *forager, start: [57.0, 31.1], heading: 317}
  f31: {<<: *forager, start: [50.3, 7.5], heading: 316}
  f32: {<<: *forager, start: [15.6, 33.5], heading: 69}
  f33: {<<: *forager, start: [19.8, 44.5], heading: 81}
  f34: {<<: *forager, start: [25.5, 2.7], heading: 22}
  f35: {<<: *forager, start: [34.3, 27.9], heading: 185}
  f36: {<<: *forager, start: [72.8, 42.6], heading: 224}
  f37: {<<: *forager, start: [71.7, 32.1], heading: 106}
  f38: {<<: *forager, start: [10.1, 6.4], heading: 86}
  f39: {<<: *forager, start: [44.3, 70.9], heading: 310}
  f40: {<<: *forager, start: [4.9, 36.8], heading: 127}
  f41: {<<: *forager, start: [24.8, 4.5], heading: 270}
  f42: {<<: *forager, start: [22.8, 72.8], heading: 333}
  f43: {<<: *forager, start: [72.1, 35.9], heading: 123}
  f44: {<<: *forager, start: [33.2, 36.9], heading: 112}
  f45: {<<: *forager, start: [31.9, 19.6], heading: 219}
  f46: {<<: *forager, start: [61.0, 37.4], heading: 16}
  f47: {<<: *forager, start: [4.6, 20.0], heading: 269}
  f48: {<<: *forager, start: [16.8, 18.4], heading: 133}
  f49: {<<: *forager, start: [12.1, 5.6], heading: 161}
  f50: {<<: *forager, start: [42.1, 72.3], heading: 206}
  f51: {<<: *forager, start: [70.4, 48.4], heading: 20}
  f52: {<<: *forager, start: [37.1, 8.6], heading: 107}
  f53: {<<: *forager, start: [68.0, 42.6], heading: 84}
  f54: {<<: *forager, start: [25.9, 48.6], heading: 328}
  f55: {<<: *forager, start: [24.4, 31.8], heading: 110}
  f56: {<<: *forager, start: [48.5, 50.7], heading: 137}
  f57: {<<: *forager, start: [26.0, 29.8], heading: 254}
  f58: {<<: *forager, start: [7.3, 70.9], heading: 321}
  f59: {<<: *forager, start: [49.5, 5.2], heading: 317}

triggers:
  SEE_CAN: {use: Detect, class: can}
  LOST_CAN: {use: NotDetected, class: can, debounce: 3}
  NEAR_CAN: {use: Near, class: can, distance: 0.8}
  HOLDING: {use: Carrying, class: can}
  AT_HOME: {use: AtGoal, goal: home, tolerance: 1.5}
  NEXT: {use: Immediate}

assemblages:
  EXPLORE: {use: Explore}
  MOVE_TO: {use: MoveTo, class: can, avoid_obstacle_sphere: 1.0, avoid_obstacle_safety_margin: 0.2}
  PICK: {use: PickUp, pickup: can, pickup_reach: 1.0}
  GO_HOME: {use: GoTo, goal: home, goal_success_radius: 0.5}
  DROP: {use: Drop}
  WAIT: {use: Stop}

fsa:
  search:                   # find a can and pick it up; then wait, holding it
    start: EXPLORE
    states:
      EXPLORE: {run: EXPLORE, go: [{if: SEE_CAN, to: MOVE_TO}]}
      MOVE_TO:
        run: MOVE_TO
        go: [{if: NEAR_CAN, to: PICK}, {if: LOST_CAN, to: EXPLORE}]
      PICK: {run: PICK, go: [{if: HOLDING, to: HELD}, {if: not HOLDING, to: EXPLORE}]}
      HELD: {run: WAIT, final: true}
  day:
    start: SEARCH
    states:
      SEARCH: {run: search, go: [{if: HOLDING, to: GO_HOME}]}
      GO_HOME: {run: GO_HOME, go: [{if: AT_HOME, to: DROP}]}
      DROP: {run: DROP, go: [{if: NEXT, to: SEARCH}]}
