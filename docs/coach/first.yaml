# A coach's first library (docs/coach.md): six plays, one of them with a flaw, and a hole in its coverage.

- id: coach-def-clear
  description: In front of our goal, clear the ball up the middle; the teammate moves up for the next ball.
  tags: [clearance, defence]
  mirror: false
  roles: [tm1, tm2]
  problem:
    ball: {x: -1800, y: 0}
    teammates:
      tm1: {x: -2050, y: 0, theta: 0}
      tm2: {x: -1500, y: 900, theta: 0}
  scope:
    ball: {tau_x: 1000, tau_y: 1200}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}
    tm2:
      - go_to: {x: -200, y: 600, theta: 0}

- id: coach-def-wing-outlet
  description: On our defensive wing, pass up the line to the teammate, who plays the ball forward.
  tags: [pass, defence, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: -1500, y: 1200}
    teammates:
      tm1: {x: -1750, y: 1200, theta: 0}
      tm2: {x: -600, y: 800, theta: 90}
  scope:
    ball: {tau_x: 800, tau_y: 700}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -200, y: 1300, theta: 180}
      - receive: {from: tm1}
      - kick: {type: right}

- id: coach-mid-through-ball
  description: From the centre, the striker holds its run for a moment, then goes for the box; a through ball finds it.
  tags: [pass, through-ball, shot, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 0}
    teammates:
      tm1: {x: -250, y: 0, theta: 0}
      tm2: {x: -1000, y: -1100, theta: 0}
  scope:
    ball: {tau_x: 900, tau_y: 700}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - wait: {seconds: 6}
      - go_to: {x: 1800, y: 800, theta: 0}
      - receive: {from: tm1}
      - shoot: {target: left}

- id: coach-mid-wing-pass
  description: On the midfield wing, pass forward to the teammate near the corner of the box, who shoots.
  tags: [pass, shot, midfield, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 1200}
    teammates:
      tm1: {x: -250, y: 1200, theta: 0}
      tm2: {x: 700, y: 500, theta: 0}
  scope:
    ball: {tau_x: 900, tau_y: 700}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1500, y: 600, theta: 180}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: coach-att-shot
  description: In front of the box, shoot; the teammate covers behind.
  tags: [shot, attack]
  mirror: false
  roles: [tm1, tm2]
  problem:
    ball: {x: 1700, y: 0}
    teammates:
      tm1: {x: 1450, y: 0, theta: 0}
      tm2: {x: 900, y: -700, theta: 0}
  scope:
    ball: {tau_x: 1000, tau_y: 800}
  solution:
    tm1:
      - get_ball
      - shoot: {target: center}
    tm2:
      - go_to: {x: 1200, y: -600, theta: 0}

- id: coach-att-wing-cross
  description: On the attacking wing, cross to the teammate in front of the goal, who shoots.
  tags: [cross, shot, attack, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1800, y: 1300}
    teammates:
      tm1: {x: 1550, y: 1300, theta: 0}
      tm2: {x: 1500, y: 0, theta: 0}
  scope:
    ball: {tau_x: 900, tau_y: 600}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1900, y: -100, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: right}
