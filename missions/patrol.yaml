# yaml-language-server: $schema=mission.schema.json
#
# patrol: two robots patrol the four corners of a yard in opposite directions.
#
# Each robot runs GoTo toward its next waypoint and moves on when AtGoal fires. They go round in
# opposite senses, so they meet head-on on the yard's sides: GoTo's avoid_agents member (its gain
# raised from the library's 0 to 1) makes them give way, and avoid_obstacles steers them round the
# rocks in the middle and the wall on the west side. A patrol never ends by itself; the run stops at
# the tick limit (outcome "timeout") with each robot's lap record in its transitions.
#
#   ethogram run patrol --seed 3
#   ethogram graph patrol --format dot | dot -Tsvg > patrol.svg
mission: patrol
description: Two robots patrol waypoints in opposite directions, avoiding each other and rocks.
ticks: 2000
seed: 3

world:
  size: [60, 60]
  dt: 0.1
  places:
    A: [10, 10]
    B: [50, 10]
    C: [50, 50]
    D: [10, 50]
  obstacles:
    discs:
      - {at: [30, 30], radius: 4}
      - {at: [30, 12], radius: 1.2}
      - {at: [48, 30], radius: 1.5}
    polygons:
      - [[7, 24], [10, 24], [13, 32], [10, 32]]     # a slanted wall on the west side
    field: {region: [[20, 40], [40, 46]], coverage: 0.08, radius: [0.4, 0.8], gap: 1.5}

agents:
  alpha:
    class: robot
    radius: 0.5
    max_speed: 1.5
    start: [10, 10]
    heading: 0
    sensor: {range: 10}
    fsa: clockwise
  beta:
    class: robot
    radius: 0.5
    max_speed: 1.5
    start: [50, 50]
    heading: 180
    sensor: {range: 10}
    fsa: counterclockwise

triggers:
  AT_A: {use: AtGoal, goal: A, tolerance: 1.0}
  AT_B: {use: AtGoal, goal: B, tolerance: 1.0}
  AT_C: {use: AtGoal, goal: C, tolerance: 1.0}
  AT_D: {use: AtGoal, goal: D, tolerance: 1.0}

assemblages:
  TO_A: &goto {use: GoTo, goal: A, avoid_agent_gain: 1.0, wander_gain: 0.1}
  TO_B: {<<: *goto, goal: B}
  TO_C: {<<: *goto, goal: C}
  TO_D: {<<: *goto, goal: D}

fsa:
  clockwise:              # A -> B -> C -> D -> A ...
    start: GO_B
    states:
      GO_B: {run: TO_B, go: [{if: AT_B, to: GO_C}]}
      GO_C: {run: TO_C, go: [{if: AT_C, to: GO_D}]}
      GO_D: {run: TO_D, go: [{if: AT_D, to: GO_A}]}
      GO_A: {run: TO_A, go: [{if: AT_A, to: GO_B}]}
  counterclockwise:       # C -> B -> A -> D -> C ...
    start: GO_B
    states:
      GO_B: {run: TO_B, go: [{if: AT_B, to: GO_A}]}
      GO_A: {run: TO_A, go: [{if: AT_A, to: GO_D}]}
      GO_D: {run: TO_D, go: [{if: AT_D, to: GO_C}]}
      GO_C: {run: TO_C, go: [{if: AT_C, to: GO_B}]}
