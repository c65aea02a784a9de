# Two-robot plays in the attacking third (x > 900), near the opponent goal (x = 2700, posts at |y| = 400).

- id: att-centre-shot-follow-up
  description: Shoot from the top of the box; the teammate crashes the far post for the rebound.
  tags: [shot, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 0}
    teammates:
      tm1: {x: 1350, y: 0, theta: 0}
      tm2: {x: 1200, y: 800, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - shoot: {target: right}
    tm2:
      - go_to: {x: 2200, y: 700, theta: -90}
      - wait: {until: ball_moving}
      - get_ball
      - shoot: {target: center}

- id: att-centre-square-pass
  description: Square pass across the top of the box to the teammate, who shoots into the far corner.
  tags: [pass, shot, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 0}
    teammates:
      tm1: {x: 1350, y: -100, theta: 30}
      tm2: {x: 1800, y: 900, theta: 180}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1900, y: 800, theta: -60}
      - receive: {from: tm1}
      - shoot: {target: right}

- id: att-centre-one-two
  description: One-two at the edge of the box; the passer goes round and finishes.
  tags: [pass, wall-pass, shot, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 0}
    teammates:
      tm1: {x: 1350, y: 0, theta: 0}
      tm2: {x: 2000, y: 700, theta: -90}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: 2200, y: -200, theta: 0}
      - receive: {from: tm2}
      - shoot: {target: center}
    tm2:
      - go_to: {x: 2000, y: 700, theta: -90}
      - receive: {from: tm1}
      - pass: {to: tm1}

- id: att-left-inside-pass
  description: From the left of the box, pass inside to the teammate at the penalty spot, who shoots.
  tags: [pass, shot, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 700}
    teammates:
      tm1: {x: 1350, y: 800, theta: -20}
      tm2: {x: 2000, y: -200, theta: 90}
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

- id: att-left-drive-and-shoot
  description: Drive into the box from the left and shoot; the teammate covers the far post.
  tags: [shot, dribble, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 700}
    teammates:
      tm1: {x: 1350, y: 700, theta: 0}
      tm2: {x: 1700, y: -600, theta: 45}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - dribble: {to: [2100, 400]}
      - shoot: {target: right}
    tm2:
      - go_to: {x: 2300, y: -500, theta: 90}
      - wait: {until: ball_moving}
      - get_ball
      - shoot: {target: center}

- id: att-wing-cross
  description: Cross from the wing to the teammate arriving in front of goal, who shoots.
  tags: [pass, cross, shot, attack, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 1400}
    teammates:
      tm1: {x: 1350, y: 1500, theta: -30}
      tm2: {x: 1600, y: 200, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 2100, y: 200, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: att-wing-back-pass
  description: From the wing, pull the ball back to the teammate at the edge of the box for a shot.
  tags: [pass, back-pass, shot, attack, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 1400}
    teammates:
      tm1: {x: 1750, y: 1500, theta: -150}
      tm2: {x: 900, y: 600, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1000, y: 600, theta: 45}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: att-wing-dribble-cross
  description: Dribble down the wing to the byline area, then cross to the teammate, who finishes.
  tags: [pass, cross, dribble, shot, attack, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 1400}
    teammates:
      tm1: {x: 1350, y: 1400, theta: 0}
      tm2: {x: 1300, y: 300, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - dribble: {to: [2250, 1100]}
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 2050, y: 0, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: right}

- id: att-box-shot-cover
  description: Shoot straight from inside the box; the teammate stays back at the edge of the box to recycle.
  tags: [shot, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 2300, y: 0}
    teammates:
      tm1: {x: 2100, y: 0, theta: 0}
      tm2: {x: 1500, y: 600, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - shoot: {target: left}
    tm2:
      - go_to: {x: 1700, y: 500, theta: -30}
      - wait: {until: ball_moving}
      - get_ball
      - shoot: {target: center}

- id: att-box-lay-off
  description: With its back to goal in the box, lay the ball off to the teammate arriving behind, who shoots.
  tags: [pass, back-pass, shot, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 2300, y: 0}
    teammates:
      tm1: {x: 2500, y: 100, theta: 180}
      tm2: {x: 1400, y: 600, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1500, y: 500, theta: -20}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: att-box-left-cutback
  description: From the left of the box, cut the ball back to the teammate at the penalty spot.
  tags: [pass, back-pass, shot, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 2300, y: 700}
    teammates:
      tm1: {x: 2400, y: 900, theta: -120}
      tm2: {x: 1700, y: -200, theta: 45}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1900, y: -100, theta: 45}
      - receive: {from: tm1}
      - shoot: {target: left}

- id: att-box-left-near-post
  description: Take the ball to the near post and shoot; the teammate waits at the penalty spot.
  tags: [shot, dribble, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 2300, y: 700}
    teammates:
      tm1: {x: 2100, y: 800, theta: 0}
      tm2: {x: 1600, y: -100, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - dribble: {to: [2300, 400]}
      - shoot: {target: right}
    tm2:
      - go_to: {x: 2000, y: -200, theta: 45}
      - wait: {until: ball_moving}
      - get_ball
      - shoot: {target: center}

- id: att-corner-cutback
  description: From the corner of the box line, cut the ball back to the teammate in front of goal.
  tags: [pass, cross, shot, attack, corner]
  roles: [tm1, tm2]
  problem:
    ball: {x: 2300, y: 1400}
    teammates:
      tm1: {x: 2450, y: 1550, theta: -120}
      tm2: {x: 1600, y: 300, theta: 45}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1900, y: 300, theta: 60}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: att-corner-back-pass
  description: From the corner, play it back to the teammate at the edge of the box, who shoots.
  tags: [pass, back-pass, shot, attack, corner]
  roles: [tm1, tm2]
  problem:
    ball: {x: 2300, y: 1400}
    teammates:
      tm1: {x: 2500, y: 1500, theta: -150}
      tm2: {x: 1400, y: 1000, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1500, y: 1000, theta: -30}
      - receive: {from: tm1}
      - shoot: {target: left}

- id: att-wing-dribble-lay-off
  description: Dribble down the line, then pass inside to the teammate at the top of the box, who shoots.
  tags: [pass, dribble, shot, attack, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 1400}
    teammates:
      tm1: {x: 1350, y: 1450, theta: 0}
      tm2: {x: 1500, y: 400, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 550}
  solution:
    tm1:
      - get_ball
      - dribble: {to: [2250, 1200]}
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1900, y: 100, theta: 60}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: att-edge-lay-back-shot
  description: At the edge of the box, lay it back to the teammate behind, who shoots first time.
  tags: [pass, back-pass, shot, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 300}
    teammates:
      tm1: {x: 1350, y: 300, theta: 0}
      tm2: {x: 700, y: -400, theta: 20}
  scope:
    ball: {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - receive: {from: tm1}
      - shoot: {target: center}
