# Two-robot plays in midfield (-900 < x < 900).

- id: mid-back-forward-pass-shot
  description: Forward pass from our half to the teammate beyond the centre, who shoots first time.
  tags: [pass, forward-pass, shot, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: -775, y: 0}
    teammates:
      tm1: {x: -975, y: 0, theta: 0}
      tm2: {x: 600, y: 800, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 600, y: 700, theta: -30}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: mid-back-wall-pass
  description: One-two around the centre circle; the passer runs through for the return and kicks on.
  tags: [pass, wall-pass, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: -775, y: 0}
    teammates:
      tm1: {x: -975, y: 0, theta: 0}
      tm2: {x: -100, y: 800, theta: -90}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: 400, y: 0, theta: 0}
      - receive: {from: tm2}
      - kick: {type: forward}
    tm2:
      - go_to: {x: -100, y: 700, theta: -90}
      - receive: {from: tm1}
      - pass: {to: tm1}

- id: mid-back-long-ball
  description: Long forward kick over the centre; the teammate runs onto it and shoots.
  tags: [through-ball, shot, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: -775, y: 0}
    teammates:
      tm1: {x: -975, y: 0, theta: 0}
      tm2: {x: 500, y: 600, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}
    tm2:
      - go_to: {x: 1000, y: 400, theta: -45}
      - get_ball
      - shoot: {target: center}

- id: mid-back-wing-through-ball
  description: Through ball down the wing; the teammate collects, cuts inside and shoots.
  tags: [pass, through-ball, shot, midfield, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: -775, y: 700}
    teammates:
      tm1: {x: -975, y: 700, theta: 0}
      tm2: {x: -200, y: 1300, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 700, y: 1300, theta: 0}
      - receive: {from: tm1}
      - dribble: {to: [1500, 900]}
      - shoot: {target: left}

- id: mid-back-inside-pass
  description: Inside pass from the wing to the teammate in the centre, who shoots from distance.
  tags: [pass, shot, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: -775, y: 700}
    teammates:
      tm1: {x: -975, y: 800, theta: -20}
      tm2: {x: 200, y: -100, theta: 90}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 300, y: 0, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: mid-back-line-pass
  description: Pass along the touch line; the teammate dribbles towards the box and shoots.
  tags: [pass, forward-pass, shot, midfield, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: -775, y: 1400}
    teammates:
      tm1: {x: -975, y: 1400, theta: 0}
      tm2: {x: 500, y: 1400, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 500, y: 1300, theta: 180}
      - receive: {from: tm1}
      - dribble: {to: [1400, 1000]}
      - shoot: {target: left}

- id: mid-back-cross-field-switch
  description: Switch the ball from the wing to the teammate in the centre-right, who shoots.
  tags: [pass, switch, shot, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: -775, y: 1400}
    teammates:
      tm1: {x: -900, y: 1550, theta: -45}
      tm2: {x: 200, y: -300, theta: 90}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 300, y: 0, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: right}

- id: mid-centre-forward-pass-return-shot
  description: From the centre circle, pass forward-left to the teammate, who plays it on into the path of the
    passer running through the right channel; the passer shoots.
  tags: [pass, forward-pass, through-ball, shot, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 0}
    teammates:
      tm1: {x: -200, y: 0, theta: 0}
      tm2: {x: 900, y: 800, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: 900, y: -400, theta: 0}
      - receive: {from: tm2}
      - shoot: {target: center}
    tm2:
      - go_to: {x: 900, y: 800, theta: -30}
      - receive: {from: tm1}
      - pass: {to: tm1}

- id: mid-centre-give-and-go
  description: Give-and-go through the centre; the passer runs onto the return pass and shoots.
  tags: [pass, wall-pass, shot, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 0}
    teammates:
      tm1: {x: -200, y: 0, theta: 0}
      tm2: {x: 600, y: 700, theta: -90}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: 1300, y: 0, theta: 0}
      - receive: {from: tm2}
      - shoot: {target: center}
    tm2:
      - go_to: {x: 600, y: 700, theta: -90}
      - receive: {from: tm1}
      - pass: {to: tm1}

- id: mid-centre-dribble-shot-support
  description: Dribble through the centre and shoot, the teammate following up for the rebound.
  tags: [shot, dribble, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 0}
    teammates:
      tm1: {x: -200, y: 0, theta: 0}
      tm2: {x: 500, y: 900, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - dribble: {to: [1000, 0]}
      - shoot: {target: center}
    tm2:
      - go_to: {x: 1800, y: 700, theta: -90}
      - wait: {until: ball_moving}
      - get_ball
      - shoot: {target: center}

- id: mid-centre-switch-wide
  description: Spread the ball wide to the winger, who runs at the box and shoots.
  tags: [pass, switch, shot, midfield, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 0}
    teammates:
      tm1: {x: -200, y: -100, theta: 30}
      tm2: {x: 700, y: 1300, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 700, y: 1300, theta: -90}
      - receive: {from: tm1}
      - dribble: {to: [1700, 1000]}
      - shoot: {target: left}

- id: mid-left-central-pass-shot
  description: From the left of the centre, pass to the teammate central at the edge of the attacking third.
  tags: [pass, forward-pass, shot, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 700}
    teammates:
      tm1: {x: -200, y: 700, theta: 0}
      tm2: {x: 1200, y: 100, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1200, y: 0, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: mid-left-overlap-cutback
  description: Through ball for the overlapping teammate, who cuts it back to the passer arriving in the box.
  tags: [pass, through-ball, wall-pass, shot, midfield, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 700}
    teammates:
      tm1: {x: -200, y: 700, theta: 0}
      tm2: {x: 500, y: 1300, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: 1700, y: 100, theta: 0}
      - receive: {from: tm2}
      - shoot: {target: center}
    tm2:
      - go_to: {x: 1400, y: 1300, theta: -90}
      - receive: {from: tm1}
      - pass: {to: tm1}

- id: mid-line-inside-pass
  description: From the touch line, pass inside to the teammate, who shoots.
  tags: [pass, shot, midfield, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 1400}
    teammates:
      tm1: {x: -200, y: 1500, theta: -30}
      tm2: {x: 900, y: 500, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 900, y: 500, theta: 120}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: mid-line-wall-pass
  description: One-two up the touch line; the passer dribbles into the box and shoots.
  tags: [pass, wall-pass, shot, midfield, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 1400}
    teammates:
      tm1: {x: -200, y: 1400, theta: 0}
      tm2: {x: 700, y: 900, theta: 90}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: 1300, y: 1400, theta: -45}
      - receive: {from: tm2}
      - dribble: {to: [2000, 900]}
      - shoot: {target: left}
    tm2:
      - go_to: {x: 700, y: 900, theta: 90}
      - receive: {from: tm1}
      - pass: {to: tm1}

- id: mid-front-pass-shot
  description: Just past halfway, pass to the teammate at the edge of the box, who shoots.
  tags: [pass, forward-pass, shot, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: 775, y: 0}
    teammates:
      tm1: {x: 575, y: 0, theta: 0}
      tm2: {x: 1800, y: 700, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1800, y: 700, theta: -45}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: mid-front-dribble-shot
  description: Dribble at the goal and shoot; the teammate waits at the far post for a rebound.
  tags: [shot, dribble, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: 775, y: 0}
    teammates:
      tm1: {x: 575, y: 0, theta: 0}
      tm2: {x: 1300, y: -900, theta: 45}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - dribble: {to: [1600, 100]}
      - shoot: {target: left}
    tm2:
      - go_to: {x: 2100, y: -700, theta: 90}
      - wait: {until: ball_moving}
      - get_ball
      - shoot: {target: center}

- id: mid-front-wing-cutback
  description: Slide the teammate down the wing; the passer arrives for the cut-back and shoots.
  tags: [pass, through-ball, wall-pass, shot, midfield, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 775, y: 700}
    teammates:
      tm1: {x: 575, y: 700, theta: 0}
      tm2: {x: 1300, y: 1200, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: 1800, y: 0, theta: 0}
      - receive: {from: tm2}
      - shoot: {target: center}
    tm2:
      - go_to: {x: 1900, y: 1100, theta: -120}
      - receive: {from: tm1}
      - pass: {to: tm1}

- id: mid-front-diagonal-pass
  description: Diagonal pass to the teammate on the far side of the box, who shoots.
  tags: [pass, forward-pass, shot, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: 775, y: 700}
    teammates:
      tm1: {x: 575, y: 800, theta: -20}
      tm2: {x: 1600, y: -300, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1600, y: -200, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: right}

- id: mid-front-line-pass
  description: From the touch line, pass into the teammate at the near corner of the box, who shoots.
  tags: [pass, shot, midfield, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 775, y: 1400}
    teammates:
      tm1: {x: 575, y: 1500, theta: -20}
      tm2: {x: 1700, y: 700, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1700, y: 700, theta: 135}
      - receive: {from: tm1}
      - shoot: {target: left}

- id: mid-front-line-back-pass
  description: Under pressure on the line, play it back to the supporting teammate, who shoots from range.
  tags: [pass, back-pass, shot, midfield, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 775, y: 1400}
    teammates:
      tm1: {x: 975, y: 1500, theta: -150}
      tm2: {x: 200, y: 700, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 300, y: 600, theta: 45}
      - receive: {from: tm1}
      - dribble: {to: [1100, 400]}
      - shoot: {target: center}

- id: mid-centre-lay-back-forward
  description: Lay the ball back to the supporting teammate behind, who plays it forward first time.
  tags: [pass, back-pass, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 0}
    teammates:
      tm1: {x: -200, y: 0, theta: 0}
      tm2: {x: -900, y: -700, theta: 30}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - receive: {from: tm1}
      - kick: {type: forward}

- id: mid-back-lay-back-switch
  description: From our half, play it back and across to the supporting teammate, who kicks it up the far side.
  tags: [pass, back-pass, switch, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: -775, y: 700}
    teammates:
      tm1: {x: -975, y: 700, theta: 0}
      tm2: {x: -1600, y: 0, theta: 20}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - receive: {from: tm1}
      - kick: {type: forward}

- id: mid-front-lay-back-shot
  description: Past halfway, lay the ball back to the teammate arriving behind, who shoots from range.
  tags: [pass, back-pass, shot, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: 775, y: 300}
    teammates:
      tm1: {x: 575, y: 300, theta: 0}
      tm2: {x: -100, y: -400, theta: 20}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - receive: {from: tm1}
      - dribble: {to: [800, -200]}
      - shoot: {target: center}
