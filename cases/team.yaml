# Plays for three and four robots.

- id: trio-build-up-through-middle
  description: Three-man move out of defence; wing, then the striker through the middle, who shoots.
  tags: [pass, three, defence]
  roles: [tm1, tm2, tm3]
  problem:
    ball: {x: -1550, y: 0}
    teammates:
      tm1: {x: -1750, y: 0, theta: 0}
      tm2: {x: -600, y: 1000, theta: 180}
      tm3: {x: 500, y: -200, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -500, y: 900, theta: -45}
      - receive: {from: tm1}
      - pass: {to: tm3}
    tm3:
      - go_to: {x: 600, y: 0, theta: 135}
      - receive: {from: tm2}
      - shoot: {target: center}

- id: trio-midfield-split-pass
  description: Split pass to the central striker while the third robot makes a decoy run wide.
  tags: [pass, three, midfield]
  roles: [tm1, tm2, tm3]
  problem:
    ball: {x: 0, y: 700}
    teammates:
      tm1: {x: -200, y: 700, theta: 0}
      tm2: {x: 900, y: 1200, theta: 0}
      tm3: {x: 1100, y: -300, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm3}
    tm2:
      - go_to: {x: 1900, y: 900, theta: -90}
      - wait: {until: ball_moving}
    tm3:
      - go_to: {x: 1200, y: -200, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: trio-wing-cross-two-runners
  description: Cross from the wing; near-post runner shoots, far-post runner follows up.
  tags: [pass, cross, three, attack, wing]
  roles: [tm1, tm2, tm3]
  problem:
    ball: {x: 1550, y: 1400}
    teammates:
      tm1: {x: 1350, y: 1500, theta: -30}
      tm2: {x: 1500, y: 500, theta: 0}
      tm3: {x: 1400, y: -500, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 2050, y: 300, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: right}
    tm3:
      - go_to: {x: 2200, y: -500, theta: 90}
      - wait: {until: ball_moving}

- id: trio-clearance-two-targets
  description: Clear from our box towards two teammates spread across midfield; the nearer one collects.
  tags: [clearance, three, defence]
  roles: [tm1, tm2, tm3]
  problem:
    ball: {x: -2300, y: 0}
    teammates:
      tm1: {x: -2500, y: 0, theta: 0}
      tm2: {x: -1000, y: 800, theta: 180}
      tm3: {x: -1000, y: -800, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}
    tm2:
      - go_to: {x: -300, y: 300, theta: 0}
      - get_ball
      - kick: {type: forward}
    tm3:
      - go_to: {x: 0, y: -700, theta: 90}

- id: quartet-switch-and-finish
  description: Four-robot move; switch to the wing, pass inside to the striker; the fourth covers at the back.
  tags: [pass, four, midfield]
  roles: [tm1, tm2, tm3, tm4]
  problem:
    ball: {x: -775, y: 0}
    teammates:
      tm1: {x: -975, y: 0, theta: 0}
      tm2: {x: 200, y: 1000, theta: 180}
      tm3: {x: 1300, y: -100, theta: 180}
      tm4: {x: -1700, y: -400, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 300, y: 900, theta: -45}
      - receive: {from: tm1}
      - pass: {to: tm3}
    tm3:
      - go_to: {x: 1400, y: 0, theta: 135}
      - receive: {from: tm2}
      - shoot: {target: center}
    tm4:
      - go_to: {x: -1500, y: -200, theta: 0}

- id: quartet-box-attack
  description: Four-robot attack; pass into the box for a shot with a rebound runner and a cover robot.
  tags: [pass, shot, four, attack]
  roles: [tm1, tm2, tm3, tm4]
  problem:
    ball: {x: 1550, y: 700}
    teammates:
      tm1: {x: 1350, y: 800, theta: -20}
      tm2: {x: 2000, y: -200, theta: 90}
      tm3: {x: 1700, y: 1200, theta: 0}
      tm4: {x: 0, y: 0, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 2000, y: -100, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: left}
    tm3:
      - go_to: {x: 2250, y: 800, theta: -90}
      - wait: {until: ball_moving}
    tm4:
      - go_to: {x: 300, y: 0, theta: 0}

- id: quartet-defensive-outlet
  description: Four-robot build-up from the back; outlet to the wing, two forwards spread wide.
  tags: [pass, four, defence]
  roles: [tm1, tm2, tm3, tm4]
  problem:
    ball: {x: -2300, y: 0}
    teammates:
      tm1: {x: -2500, y: -100, theta: 30}
      tm2: {x: -1700, y: 900, theta: 0}
      tm3: {x: -300, y: 800, theta: 180}
      tm4: {x: -300, y: -800, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -1400, y: 1200, theta: 0}
      - receive: {from: tm1}
      - pass: {to: tm3}
    tm3:
      - go_to: {x: -200, y: 900, theta: 0}
      - receive: {from: tm2}
      - kick: {type: forward}
    tm4:
      - go_to: {x: 200, y: -600, theta: 90}
