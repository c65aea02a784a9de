# Two-robot plays in our defensive third (x < -900). We defend the -x goal; y > 0 is our left when attacking.
# Every case with mirror: true also exists y-mirrored (id suffix ~m), so these cover both wings.

- id: def-centre-clear-to-runner
  description: Clear the ball up the middle; the teammate runs onto the clearance.
  tags: [clearance, defence]
  roles: [tm1, tm2]
  problem:
    ball: {x: -2300, y: 0}
    teammates:
      tm1: {x: -2500, y: 0, theta: 0}
      tm2: {x: -1300, y: 600, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}
    tm2:
      - go_to: {x: -500, y: 400, theta: 0}
      - get_ball
      - kick: {type: forward}

- id: def-centre-outlet-wing
  description: Play the ball out of the goal area to the teammate waiting wide on the wing.
  tags: [pass, defence]
  roles: [tm1, tm2]
  problem:
    ball: {x: -2300, y: 0}
    teammates:
      tm1: {x: -2500, y: -100, theta: 30}
      tm2: {x: -1700, y: 900, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -1400, y: 1200, theta: 0}
      - receive: {from: tm1}
      - kick: {type: forward}

- id: def-centre-short-outlet
  description: Short pass to the teammate stepping in front of the penalty area, who turns and clears.
  tags: [pass, defence]
  roles: [tm1, tm2]
  problem:
    ball: {x: -2300, y: 0}
    teammates:
      tm1: {x: -2500, y: 0, theta: 0}
      tm2: {x: -1800, y: 800, theta: -90}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -1700, y: 700, theta: 0}
      - receive: {from: tm1}
      - dribble: {to: [-900, 900]}
      - kick: {type: forward}

- id: def-wing-clear-up-line
  description: Clear the ball up the wing; the teammate drops back to collect it.
  tags: [clearance, defence, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: -2300, y: 700}
    teammates:
      tm1: {x: -2500, y: 700, theta: 0}
      tm2: {x: -900, y: 1300, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}
    tm2:
      - go_to: {x: -500, y: 900, theta: 0}
      - get_ball
      - kick: {type: forward}

- id: def-wing-pass-forward
  description: From the back of the wing, pass forward to the teammate showing for the ball.
  tags: [pass, forward-pass, defence, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: -2300, y: 700}
    teammates:
      tm1: {x: -2500, y: 600, theta: 0}
      tm2: {x: -1000, y: 1300, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -1100, y: 1100, theta: 0}
      - receive: {from: tm1}
      - kick: {type: forward}

- id: def-corner-clear
  description: Get the ball out of our corner with a forward kick along the line; the teammate collects it.
  tags: [clearance, defence, corner]
  roles: [tm1, tm2]
  problem:
    ball: {x: -2300, y: 1400}
    teammates:
      tm1: {x: -2500, y: 1300, theta: 0}
      tm2: {x: -900, y: 900, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}
    tm2:
      - go_to: {x: -500, y: 1100, theta: 0}
      - get_ball
      - kick: {type: forward}

- id: def-corner-square-pass
  description: From our corner, square the ball to the teammate in front of the penalty area.
  tags: [pass, defence, corner]
  roles: [tm1, tm2]
  problem:
    ball: {x: -2300, y: 1400}
    teammates:
      tm1: {x: -2450, y: 1500, theta: -45}
      tm2: {x: -1600, y: 300, theta: 90}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -1700, y: 400, theta: 0}
      - receive: {from: tm1}
      - kick: {type: forward}

- id: def-back-outlet-short
  description: A short outlet pass from in front of our goal to the teammate on the near wing.
  tags: [pass, defence]
  roles: [tm1, tm2]
  problem:
    ball: {x: -2300, y: 0}
    teammates:
      tm1: {x: -2500, y: 0, theta: 45}
      tm2: {x: -2000, y: 1100, theta: -90}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -1900, y: 900, theta: 0}
      - receive: {from: tm1}
      - kick: {type: forward}

- id: def-mid-forward-pass
  description: Step out of defence with a forward pass to the teammate in the centre circle.
  tags: [pass, forward-pass, defence]
  roles: [tm1, tm2]
  problem:
    ball: {x: -1550, y: 0}
    teammates:
      tm1: {x: -1750, y: 0, theta: 0}
      tm2: {x: -400, y: 500, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -300, y: 600, theta: 0}
      - receive: {from: tm1}
      - kick: {type: forward}

- id: def-mid-wall-pass
  description: Give-and-go out of defence; the passer runs forward for the return ball.
  tags: [pass, wall-pass, defence]
  roles: [tm1, tm2]
  problem:
    ball: {x: -1550, y: 0}
    teammates:
      tm1: {x: -1750, y: 0, theta: 0}
      tm2: {x: -900, y: 800, theta: -90}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: -500, y: -100, theta: 0}
      - receive: {from: tm2}
      - kick: {type: forward}
    tm2:
      - go_to: {x: -900, y: 700, theta: -90}
      - receive: {from: tm1}
      - pass: {to: tm1}

- id: def-wing-line-pass
  description: Pass up the line to the teammate on the wing, who dribbles into midfield.
  tags: [pass, forward-pass, defence, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: -1550, y: 700}
    teammates:
      tm1: {x: -1750, y: 700, theta: 0}
      tm2: {x: -300, y: 1300, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -300, y: 1200, theta: 180}
      - receive: {from: tm1}
      - dribble: {to: [600, 1000]}
      - kick: {type: forward}

- id: def-wing-escape-wall-pass
  description: Escape pressure on the wing with a one-two through the centre.
  tags: [pass, wall-pass, defence, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: -1550, y: 700}
    teammates:
      tm1: {x: -1750, y: 700, theta: 0}
      tm2: {x: -1100, y: 0, theta: 90}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: -700, y: 1000, theta: 0}
      - receive: {from: tm2}
      - kick: {type: forward}
    tm2:
      - go_to: {x: -1000, y: 100, theta: 90}
      - receive: {from: tm1}
      - pass: {to: tm1}

- id: def-wing-switch-play
  description: Switch play from the wing into the centre, where the teammate turns and clears forward.
  tags: [pass, defence, wing, switch]
  roles: [tm1, tm2]
  problem:
    ball: {x: -1550, y: 1400}
    teammates:
      tm1: {x: -1700, y: 1500, theta: -30}
      tm2: {x: -1000, y: 0, theta: 90}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -900, y: -100, theta: 90}
      - receive: {from: tm1}
      - kick: {type: forward}

- id: def-wing-through-ball
  description: Through ball down the line for the teammate running into the space ahead.
  tags: [pass, through-ball, defence, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: -1550, y: 1400}
    teammates:
      tm1: {x: -1750, y: 1400, theta: 0}
      tm2: {x: -900, y: 900, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -100, y: 1300, theta: 0}
      - receive: {from: tm1}
      - kick: {type: forward}

- id: def-lay-back-outlet
  description: Under pressure in our half, play it back to the covering teammate, who clears up the line.
  tags: [pass, back-pass, clearance, defence]
  roles: [tm1, tm2]
  problem:
    ball: {x: -1300, y: 300}
    teammates:
      tm1: {x: -1500, y: 300, theta: 0}
      tm2: {x: -2100, y: -400, theta: 30}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - receive: {from: tm1}
      - kick: {type: forward}
