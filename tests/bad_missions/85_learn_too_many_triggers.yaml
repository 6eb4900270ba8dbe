# Mistake: 17 state triggers: more than the 16 a Q-table state may have.
# expect: 66:13: error: learn.triggers: expected at most 16 items, found a list of 17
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
  T01: {use: Timeout, seconds: 1}
  T02: {use: Timeout, seconds: 2}
  T03: {use: Timeout, seconds: 3}
  T04: {use: Timeout, seconds: 4}
  T05: {use: Timeout, seconds: 5}
  T06: {use: Timeout, seconds: 6}
  T07: {use: Timeout, seconds: 7}
  T08: {use: Timeout, seconds: 8}
  T09: {use: Timeout, seconds: 9}
  T10: {use: Timeout, seconds: 10}
  T11: {use: Timeout, seconds: 11}
  T12: {use: Timeout, seconds: 12}
  T13: {use: Timeout, seconds: 13}
  T14: {use: Timeout, seconds: 14}
  T15: {use: Timeout, seconds: 15}
  T16: {use: Timeout, seconds: 16}
  T17: {use: Timeout, seconds: 17}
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
  triggers: [T01, T02, T03, T04, T05, T06, T07, T08, T09, T10, T11, T12, T13, T14, T15, T16, T17]
  actions: [WAIT, INTERCEPT, TERMINATE]
  reward:
    - {action: TERMINATE, if: NEAR, value: 10}
