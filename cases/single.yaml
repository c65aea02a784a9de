# One-robot cases: the fallback when the teammate is not available (retrieval takes cases with fewer robots when
# none with as many robots as available matches: docs/retrieval.md).

- id: solo-goal-area-clear
  description: Alone in front of our goal, clear the ball straight up the field.
  tags: [solo, clearance, defence]
  mirror: false
  roles: [tm1]
  problem:
    ball: {x: -2300, y: 0}
    teammates:
      tm1: {x: -2500, y: 0, theta: 0}
  scope:
    ball: {tau_x: 700, tau_y: 700}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}

- id: solo-defence-wing-clear
  description: Alone on the defensive wing, clear the ball up the line.
  tags: [solo, clearance, defence, wing]
  roles: [tm1]
  problem:
    ball: {x: -1900, y: 1100}
    teammates:
      tm1: {x: -2100, y: 1100, theta: 0}
  scope:
    ball: {tau_x: 800, tau_y: 700}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}

- id: solo-midfield-carry
  description: Alone in midfield, carry the ball forward and shoot from the edge of the attacking third.
  tags: [solo, dribble, shot, midfield]
  mirror: false
  roles: [tm1]
  problem:
    ball: {x: -200, y: 0}
    teammates:
      tm1: {x: -400, y: 0, theta: 0}
  scope:
    ball: {tau_x: 900, tau_y: 700}
  solution:
    tm1:
      - get_ball
      - dribble: {to: [1100, 0]}
      - shoot: {target: center}

- id: solo-midfield-wing-clear
  description: Alone on the midfield wing, kick the ball forward along the line.
  tags: [solo, midfield, wing]
  roles: [tm1]
  problem:
    ball: {x: -300, y: 1200}
    teammates:
      tm1: {x: -500, y: 1200, theta: 0}
  scope:
    ball: {tau_x: 900, tau_y: 700}
  solution:
    tm1:
      - get_ball
      - kick: {type: forward}

- id: solo-front-wing-drive
  description: Alone on the wing past halfway, dribble towards the box and shoot.
  tags: [solo, dribble, shot, attack, wing]
  roles: [tm1]
  problem:
    ball: {x: 1000, y: 1000}
    teammates:
      tm1: {x: 800, y: 1000, theta: 0}
  scope:
    ball: {tau_x: 700, tau_y: 700}
  solution:
    tm1:
      - get_ball
      - dribble: {to: [1800, 600]}
      - shoot: {target: left}

- id: solo-edge-of-box-shot
  description: Alone at the top of the box, shoot.
  tags: [solo, shot, attack]
  mirror: false
  roles: [tm1]
  problem:
    ball: {x: 1700, y: 0}
    teammates:
      tm1: {x: 1500, y: 0, theta: 0}
  scope:
    ball: {tau_x: 700, tau_y: 600}
  solution:
    tm1:
      - get_ball
      - shoot: {target: center}

- id: solo-box-angle-shot
  description: Alone at the side of the box, step in and shoot at the far post.
  tags: [solo, dribble, shot, attack]
  roles: [tm1]
  problem:
    ball: {x: 2200, y: 900}
    teammates:
      tm1: {x: 2000, y: 900, theta: 0}
  scope:
    ball: {tau_x: 600, tau_y: 700}
  solution:
    tm1:
      - get_ball
      - dribble: {to: [2250, 450]}
      - shoot: {target: right}
