# Two-robot plays against one or two opponents (the 2-vs-2 setting: a defender and a goalie; docs/fieldsim.md).
# Opponent scopes are ellipses around each case opponent; the pass and shot lanes must stay clear.

- id: opp-mid-defender-ahead-wing-pass
  description: A defender blocks the way to goal; go round it with a pass to the teammate on the wing.
  tags: [pass, opponents, midfield]
  roles: [tm1, tm2]
  problem:
    ball: {x: 775, y: 0}
    teammates:
      tm1: {x: 575, y: 0, theta: 0}
      tm2: {x: 1300, y: 1000, theta: 180}
    opponents:
      - {x: 1400, y: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
    opponents:
      - {tau_x: 500, tau_y: 400}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1400, y: 1000, theta: -60}
      - receive: {from: tm1}
      - dribble: {to: [2000, 800]}
      - shoot: {target: left}

- id: opp-att-defender-inside-square
  description: A defender closes the near post; square the ball to the teammate for a shot at the far post.
  tags: [pass, shot, opponents, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 700}
    teammates:
      tm1: {x: 1350, y: 700, theta: 0}
      tm2: {x: 1500, y: -400, theta: 90}
    opponents:
      - {x: 2000, y: 600}
  scope:
    ball: {tau_x: 600, tau_y: 500}
    opponents:
      - {tau_x: 400, tau_y: 400}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1600, y: -300, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: right}

- id: opp-def-pressed-wide-outlet
  description: An attacker presses in front of us in defence; play around it to the teammate out wide.
  tags: [pass, opponents, defence]
  roles: [tm1, tm2]
  problem:
    ball: {x: -1550, y: 0}
    teammates:
      tm1: {x: -1750, y: 0, theta: 0}
      tm2: {x: -1400, y: 1200, theta: -90}
    opponents:
      - {x: -1100, y: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
    opponents:
      - {tau_x: 500, tau_y: 400}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -1300, y: 1100, theta: 0}
      - receive: {from: tm1}
      - kick: {type: forward}

- id: opp-mid-two-markers-line-pass
  description: Two opponents crowd the centre; pass up the line to the teammate, who carries it and shoots.
  tags: [pass, opponents, midfield, wing]
  roles: [tm1, tm2]
  problem:
    ball: {x: 0, y: 700}
    teammates:
      tm1: {x: -200, y: 700, theta: 0}
      tm2: {x: 700, y: 1500, theta: 180}
    opponents:
      - {x: 600, y: 500}
      - {x: 1300, y: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
    opponents:
      - {tau_x: 500, tau_y: 400}
      - {tau_x: 600, tau_y: 500}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 800, y: 1400, theta: -45}
      - receive: {from: tm1}
      - dribble: {to: [1900, 1000]}
      - shoot: {target: left}

- id: opp-box-goalie-and-defender-cutback
  description: Goalie on the near post, a defender closing us down; cut the ball back to the teammate, who shoots past the goalie.
  tags: [pass, back-pass, shot, opponents, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 2300, y: 700}
    teammates:
      tm1: {x: 2400, y: 900, theta: -120}
      tm2: {x: 1600, y: -200, theta: 45}
    opponents:
      - {x: 2600, y: 250}
      - {x: 2000, y: 800}
  scope:
    ball: {tau_x: 600, tau_y: 500}
    opponents:
      - {tau_x: 300, tau_y: 300}
      - {tau_x: 400, tau_y: 400}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1700, y: -300, theta: 45}
      - receive: {from: tm1}
      - shoot: {target: right}

- id: opp-edge-goalie-one-two
  description: Goalie at the near post, a defender at the top of the box; one-two round the defender, shoot at the far post.
  tags: [pass, wall-pass, shot, opponents, attack]
  roles: [tm1, tm2]
  problem:
    ball: {x: 1550, y: 0}
    teammates:
      tm1: {x: 1350, y: 0, theta: 0}
      tm2: {x: 1900, y: 900, theta: -90}
    opponents:
      - {x: 2600, y: -330}
      - {x: 1900, y: 0}
  scope:
    ball: {tau_x: 600, tau_y: 500}
    opponents:
      - {tau_x: 300, tau_y: 300}
      - {tau_x: 400, tau_y: 400}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
      - go_to: {x: 1800, y: -500, theta: 0}
      - go_to: {x: 2300, y: -450, theta: 45}
      - receive: {from: tm2}
      - shoot: {target: left}
    tm2:
      - go_to: {x: 1900, y: 800, theta: -90}
      - receive: {from: tm1}
      - pass: {to: tm1}
