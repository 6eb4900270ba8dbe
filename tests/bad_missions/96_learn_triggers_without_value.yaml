# Mistake: a learn block whose triggers key has no value (the list was left for later).
# expect: 49:12: error: learn.triggers: expected a list of 1 to 16 trigger names (the state, first is the highest bit), found null
mission: small_intercept
world:
  size: [100, 100]
  roads:
    main: {points: [[0, 70], [100, 70]], width: 4}
agents:
  tank:
    start: [5, 70]
    sensor: {range: 5}
    fsa: drive
  mine:
    max_speed: 2.0
    start: [50, 30]
    sensor: {range: 80}
    fsa: hunt
triggers:
  NEAR: {use: Near, target: tank, distance: 2.0}
  CAN_INTERCEPT: {use: CanIntercept, target: tank}
  CAUGHT: {use: Near, target: mine, distance: 2.0}
assemblages:
  WAIT: {use: Stop}
  INTERCEPT: {use: Intercept, target: tank}
  TERMINATE: {use: Terminate, detonate: 2.0, end_scenario: true}
  DRIVE: {use: FollowRoad, road: main}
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
        go: [{if: CAUGHT, to: STOPPED}]
      STOPPED: {run: WAIT, final: true}
learn:
  agent: mine
  triggers:
  actions: [WAIT, INTERCEPT, TERMINATE]
  reward:
    - {action: TERMINATE, if: NEAR, value: 10}
