# Two-robot plays against the 2-vs-2 defence (docs/experiments.md, `casecoord scenarios`): a defender in front
# of the ball, a goalie on its line. The goalie drifts to the ball's side, so the shots go to the far post.
# Opponent scopes are ellipses around each case opponent; every pass and shot lane must stay clear of every
# opponent seen (docs/retrieval.md).

- id: vs-mid-centre-split-to-the-wing
  description: The defender stands in front of the ball in midfield; split it with a pass to the teammate up the wing, who carries the ball on and shoots at the far post.
  tags: [pass, dribble, shot, opponents, midfield, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 0}
    teammates:
      tm1: {x: -200, y: 0, theta: 0}
      tm2: {x: -100, y: 900, theta: 0}
    opponents:
      - {x: 1100, y: 0}
  scope:
    ball: {tau_x: 500, tau_y: 450}
    opponents:
      - {tau_x: 500, tau_y: 450}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 600, y: 1000, theta: -30}
      - receive: {from: tm1}
      - dribble: {to: [1500, 900]}
      - shoot: {target: right}

- id: vs-mid-centre-wide-and-inside
  description: The defender blocks the middle; go wide to the teammate, who plays it back inside to the passer running past the defender, who shoots.
  tags: [pass, wall-pass, shot, opponents, midfield, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 0}
    teammates:
      tm1: {x: -200, y: 0, theta: 0}
      tm2: {x: 300, y: 1000, theta: -60}
    opponents:
      - {x: 1100, y: 0}
  scope:
    ball: {tau_x: 500, tau_y: 450}
    opponents:
      - {tau_x: 500, tau_y: 450}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: 900, y: 700, theta: 0}
      - go_to: {x: 1500, y: 500, theta: 0}
      - receive: {from: tm2}
      - shoot: {target: right}
    tm2:
      - go_to: {x: 500, y: 1100, theta: -90}
      - receive: {from: tm1}
      - pass: {to: tm1}

- id: vs-mid-wing-inside-pass
  description: On the wing in midfield with the defender inside us; pass across to the teammate in the middle, who dribbles on and shoots.
  tags: [pass, dribble, shot, opponents, midfield, wing, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 1100}
    teammates:
      tm1: {x: -200, y: 1100, theta: 0}
      tm2: {x: -100, y: -300, theta: 0}
    opponents:
      - {x: 1000, y: 700}
  scope:
    ball: {tau_x: 500, tau_y: 400}
    opponents:
      - {tau_x: 500, tau_y: 450}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 500, y: -400, theta: 90}
      - receive: {from: tm1}
      - dribble: {to: [1400, -500]}
      - shoot: {target: left}

- id: vs-mid-wing-down-the-line
  description: On the wing in midfield, the defender inside; send the teammate down the line, where it carries the ball to the edge of the area and shoots.
  tags: [pass, dribble, shot, opponents, midfield, wing, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 1100}
    teammates:
      tm1: {x: -200, y: 1100, theta: 0}
      tm2: {x: 300, y: 1500, theta: 0}
    opponents:
      - {x: 1000, y: 700}
  scope:
    ball: {tau_x: 500, tau_y: 400}
    opponents:
      - {tau_x: 500, tau_y: 450}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 900, y: 1500, theta: 0}
      - receive: {from: tm1}
      - dribble: {to: [1700, 1200]}
      - shoot: {target: right}

- id: vs-box-centre-square-past-the-defender
  description: The ball just outside the area, the defender on it; square it to the teammate beside the area, who shoots at the far post.
  tags: [pass, shot, opponents, attack, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1450, y: 0}
    teammates:
      tm1: {x: 1250, y: 0, theta: 0}
      tm2: {x: 1000, y: 900, theta: 0}
    opponents:
      - {x: 1900, y: -150}
  scope:
    ball: {tau_x: 450, tau_y: 400}
    opponents:
      - {tau_x: 450, tau_y: 450}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1600, y: 900, theta: -90}
      - receive: {from: tm1}
      - shoot: {target: right}

- id: vs-box-centre-lay-back-shot
  description: The defender presses the ball at the edge of the area; lay it back to the teammate behind, who shoots before the defender turns.
  tags: [pass, back-pass, shot, opponents, attack, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1450, y: 0}
    teammates:
      tm1: {x: 1250, y: 0, theta: 0}
      tm2: {x: 700, y: 500, theta: 0}
    opponents:
      - {x: 1900, y: -150}
  scope:
    ball: {tau_x: 450, tau_y: 400}
    opponents:
      - {tau_x: 450, tau_y: 450}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 800, y: 600, theta: -30}
      - receive: {from: tm1}
      - shoot: {target: left}

- id: vs-box-wing-cutback
  description: Beside the area on the wing, the defender between the ball and the goal; cut it back to the teammate at the edge of the area, who shoots at the far post.
  tags: [pass, back-pass, shot, opponents, attack, wing, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1450, y: 1100}
    teammates:
      tm1: {x: 1250, y: 1100, theta: 0}
      tm2: {x: 1100, y: -200, theta: 0}
    opponents:
      - {x: 1850, y: 800}
  scope:
    ball: {tau_x: 450, tau_y: 400}
    opponents:
      - {tau_x: 450, tau_y: 450}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1400, y: -100, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: left}

- id: vs-box-wing-carry-and-shoot
  description: Beside the area on the wing with the defender inside; the teammate draws the defender off, and the ball carrier dribbles along the line and shoots at the far post.
  tags: [dribble, shot, decoy, opponents, attack, wing, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1450, y: 1100}
    teammates:
      tm1: {x: 1250, y: 1100, theta: 0}
      tm2: {x: 1100, y: 300, theta: 0}
    opponents:
      - {x: 1850, y: 800}
  scope:
    ball: {tau_x: 450, tau_y: 400}
    opponents:
      - {tau_x: 450, tau_y: 450}
  solution:
    tm1:
      - get_ball
      - dribble: {to: [2000, 1400]}
      - shoot: {target: right}
    tm2:
      - go_to: {x: 1700, y: 200, theta: 90}
      - wait: {seconds: 3}

- id: vs-mid-through-ball-past-two
  description: The defender steps up in front of the ball, the goalie stays home; a through ball to the teammate running past the defender on the side, who shoots at the far post.
  tags: [pass, shot, opponents, midfield, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 300, y: 0}
    teammates:
      tm1: {x: 100, y: 0, theta: 0}
      tm2: {x: 200, y: -800, theta: 0}
    opponents:
      - {x: 1200, y: 0}
      - {x: 2500, y: -330}
  scope:
    ball: {tau_x: 500, tau_y: 450}
    opponents:
      - {tau_x: 500, tau_y: 450}
      - {tau_x: 300, tau_y: 400}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1300, y: -900, theta: 60}
      - receive: {from: tm1}
      - dribble: {to: [1800, -700]}
      - shoot: {target: left}

- id: vs-box-goalie-near-post-square
  description: Near the corner of the area, the goalie covering the near post and the defender ahead; square the ball to the teammate, who shoots into the far corner.
  tags: [pass, shot, opponents, attack, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1800, y: 800}
    teammates:
      tm1: {x: 1600, y: 800, theta: 0}
      tm2: {x: 1300, y: -300, theta: 0}
    opponents:
      - {x: 2150, y: 900}
      - {x: 2520, y: 300}
  scope:
    ball: {tau_x: 450, tau_y: 400}
    opponents:
      - {tau_x: 450, tau_y: 450}
      - {tau_x: 300, tau_y: 300}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1700, y: -300, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: right}

- id: vs-def-defender-pressing-switch
  description: In our half with an opponent pressing the ball; switch play to the teammate on the far side, who clears it up the field.
  tags: [pass, clearance, opponents, defence, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: -1000, y: 600}
    teammates:
      tm1: {x: -1200, y: 600, theta: 0}
      tm2: {x: -1100, y: -900, theta: 0}
    opponents:
      - {x: -400, y: 600}
  scope:
    ball: {tau_x: 600, tau_y: 500}
    opponents:
      - {tau_x: 500, tau_y: 450}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -900, y: -1000, theta: 60}
      - receive: {from: tm1}
      - kick: {type: forward}

- id: vs-mid-defender-beside-give-and-go
  description: The defender beside the ball in midfield; give and go round it, the passer takes the return pass and shoots.
  tags: [pass, wall-pass, shot, opponents, midfield, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 600, y: 300}
    teammates:
      tm1: {x: 400, y: 300, theta: 0}
      tm2: {x: 1100, y: 1000, theta: -90}
    opponents:
      - {x: 1100, y: 150}
  scope:
    ball: {tau_x: 500, tau_y: 450}
    opponents:
      - {tau_x: 450, tau_y: 450}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: 1400, y: 500, theta: 45}
      - receive: {from: tm2}
      - shoot: {target: right}
    tm2:
      - go_to: {x: 1100, y: 1000, theta: -90}
      - receive: {from: tm1}
      - pass: {to: tm1}

- id: vs-att-defender-behind-quick-shot
  description: In front of the area with the defender still behind the ball; lay it off to the teammate at the top of the area for a first shot at the far post.
  tags: [pass, shot, opponents, attack, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1200, y: 400}
    teammates:
      tm1: {x: 1000, y: 400, theta: 0}
      tm2: {x: 1300, y: -500, theta: 45}
    opponents:
      - {x: 700, y: 200}
  scope:
    ball: {tau_x: 500, tau_y: 450}
    opponents:
      - {tau_x: 500, tau_y: 450}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1500, y: -400, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: left}

- id: vs-mid-wing-defender-ahead-cross
  description: Up the wing with the defender ahead on the line; cross early to the teammate arriving in the middle, who shoots at the far post.
  tags: [pass, cross, shot, opponents, midfield, wing, versus]
  roles: [tm1, tm2]
  problem:
    ball: {x: 700, y: 1300}
    teammates:
      tm1: {x: 500, y: 1300, theta: 0}
      tm2: {x: 600, y: 100, theta: 0}
    opponents:
      - {x: 1400, y: 1300}
  scope:
    ball: {tau_x: 500, tau_y: 400}
    opponents:
      - {tau_x: 450, tau_y: 400}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1500, y: 200, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: right}
