# yaml-language-server: $schema=mission.schema.json
#
# intercept: the anti-tank mine of Martinson, Stoytchev and Arkin, "Robot Behavioral Selection
# Using Q-learning" (IROS 2002).
#
# An enemy tank drives east along a road across the top of the scene. The mine waits south of an
# obstacle field it must cross (the field's box spans the mine's whole way, so it cannot go
# around). The mine's one sensor reports the tank's position; the tank's velocity comes from the
# track. Two triggers give its perceptual state, written NEAR,CAN_INTERCEPT:
#   NEAR           the tank is within detonation range (2 m);
#   CAN_INTERCEPT  the mine, at top speed, reaches the tank's path ahead of the tank.
# The hand-drawn FSA below is the paper's "lying in wait" solution: WAIT until CAN_INTERCEPT,
# INTERCEPT (head for the collision point; with none, straight ahead), TERMINATE (detonate, end
# the scenario) when NEAR. The tank stops when the mine catches it, as in the paper.
#
#   ethogram run intercept --seed 1          # ends with the tank destroyed
#   ethogram graph intercept                 # both FSAs as Mermaid diagrams
#   ethogram run intercept --set world.obstacles.field.coverage=0.2
mission: intercept
description: The paper's anti-tank mine intercepts a tank driving along a road.
ticks: 300
seed: 1

world:
  size: [100, 100]          # m
  dt: 0.1                   # s per tick: 300 ticks are 30 s
  obstacles:
    field: {region: [[10, 40], [90, 60]], coverage: 0.10, radius: [1.0, 2.0]}
  roads:
    main: {points: [[0, 70], [100, 70]], width: 4}

agents:
  tank:
    radius: 1.0
    max_speed: 1.0          # m/s
    mass: 20                # kg: the mine cannot shove it
    traction: 1000          # N: the same acceleration as the mine
    start: [5, 70]
    heading: 0
    sensor: {range: 5}
    fsa: drive
  mine:
    radius: 0.5
    max_speed: 2.0          # m/s
    start: [50, 30]
    heading: 90             # facing the road
    sensor: {range: 80}
    fsa: hunt

triggers:
  NEAR: {use: Near, target: tank, distance: 2.0}
  CAN_INTERCEPT: {use: CanIntercept, target: tank}
  CAUGHT: {use: Near, target: mine, distance: 2.0}
  AT_END: {use: AtGoal, goal: [98, 70], tolerance: 1.0}

assemblages:
  WAIT: {use: Stop}
  INTERCEPT: {use: Intercept, target: tank}
  TERMINATE: {use: Terminate, detonate: 2.0, end_scenario: true}
  DRIVE: {use: FollowRoad, road: main}
  HALT: {use: Stop}

fsa:
  hunt:
    start: WAIT
    states:
      WAIT:
        run: WAIT
        go: [{if: CAN_INTERCEPT, to: INTERCEPT}]
      INTERCEPT:
        run: INTERCEPT
        go:
          - {if: NEAR, to: TERMINATE}
          - {if: not CAN_INTERCEPT, to: WAIT}
      TERMINATE: {run: TERMINATE, final: true}
  drive:
    start: DRIVE
    states:
      DRIVE:
        run: DRIVE
        go:
          - {if: CAUGHT, to: STOPPED}
          - {if: AT_END, to: ARRIVED}
      STOPPED: {run: HALT, final: true}
      ARRIVED: {run: HALT, final: true}

# The paper's learning task: the mine's transitions are learned, the tank keeps its FSA.
#   ethogram learn intercept --seed 1
learn:
  agent: mine
  triggers: [NEAR, CAN_INTERCEPT]       # state bits, NEAR high: "10" = near, not interceptible
  actions: [WAIT, INTERCEPT, TERMINATE]
  reward:
    - {action: TERMINATE, if: NEAR, value: 10}
  scenarios: 200
  ticks: 300
  # The defaults are the paper's: gamma 0.9; alpha 1.0 x 0.99 per update; epsilon 0.5 x 0.99
  # (per scenario: the paper gives no clock); Q uniform in [0, 1); decisions when the bits change
  # or a reward arrives; no terminal state after TERMINATE (terminal: paper).
  policies:                            # the paper's two successful policies
    lie_in_wait: {"00": WAIT, "01": INTERCEPT, "10": TERMINATE, "11": TERMINATE}
    patrol: {"00": INTERCEPT, "01": INTERCEPT, "10": TERMINATE, "11": TERMINATE}
