# Three cases with the mistakes a coach makes (docs/case-format.md shows what `casecoord cases validate` says).
# Not part of the library: the library is cases/.

- id: attack-left-wing-overlap-and-cut-back-to-the-far-post
  roles: [tm1, tm2]
  problem:
    ball: {x: 1500, y: 1900}
    teammates:
      tm1: {x: 1300, y: 1700, theta: 0}
      tm2: {x: 2200, y: 300, theta: 180}
  scope:
    ball: {tau_x: 500, tau_y: 400}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm3}
    tm2:
      - receive: {from: tm1}
      - shoot: {target: center}

- id: mid-carry-and-clear
  description: Carry the ball forward, then clear it.
  tags: carry
  roles: [tm1, tm2, tm3, tm4, tm5]
  problem:
    ball: {x: 0, y: -600}
    teammates:
      tm1: {x: -200, y: -600, theta: 180}
      tm2: {x: 800, y: 0, theta: 400}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - dribble: {to: {x: 600, y: -600}}
      - kick: {type: forward}
    tm2:
      - go_to: {x: 3000, y: 0}
      - receive: {from: tm1}

- id: def-hold-and-long-pass
  description: Hold the ball until the winger is free, then play it long.
  roles: [tm1, tm2]
  problem:
    ball: {x: -1800, y: 0}
    teammates:
      tm1: {x: -2000, y: 0, theta: 0}
      tm2: {x: 1000, y: -1600, theta: 180}
  scop:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - wait: {seconds: 1.5}
      - wait: {seconds: 1}
      - pass: {to: tm2}
    tm2:
      - receive: {from: tm1}
      - kick: {type: forward}
