# Set plays: cases for our team's set plays (the GameController's goal kick, corner kick, kick-in, penalty kick;
# docs/gamecontroller.md). The coordinator retrieves them only while our team takes that set play, and then only
# them. Ball spots as the simulated referee places the ball (fieldsim.gamecontroller): a kick-in on the touchline
# where the ball went out, a corner kick at the corner, a goal kick at the corner of our penalty area, a penalty
# kick on the penalty mark.

- id: corner-cross-to-the-far-post
  description: Corner kick; the taker crosses to the teammate waiting in front of goal, who shoots.
  tags: [set_play, corner, pass, shot]
  set_play: corner_kick
  roles: [tm1, tm2]
  problem:
    ball: {x: 2650, y: 1750}
    teammates:
      tm1: {x: 2400, y: 1650, theta: 20}
      tm2: {x: 1600, y: 400, theta: 0}
  scope:
    ball: {tau_x: 350, tau_y: 300}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1900, y: 250, theta: 60}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: corner-short-and-shot
  description: Short corner; the taker plays it back to the teammate at the edge of the area, who shoots.
  tags: [set_play, corner, pass, shot]
  set_play: corner_kick
  roles: [tm1, tm2]
  problem:
    ball: {x: 2650, y: 1750}
    teammates:
      tm1: {x: 2400, y: 1650, theta: 20}
      tm2: {x: 1500, y: 1300, theta: 0}
  scope:
    ball: {tau_x: 350, tau_y: 300}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1750, y: 1100, theta: 30}
      - receive: {from: tm1}
      - shoot: {target: left}

- id: kick-in-attack-inside-pass
  description: Kick-in in the attacking half; the taker passes inside to the teammate, who shoots.
  tags: [set_play, kick_in, pass, shot, attack]
  set_play: kick_in
  roles: [tm1, tm2]
  problem:
    ball: {x: 1100, y: 1750}
    teammates:
      tm1: {x: 900, y: 1600, theta: 0}
      tm2: {x: 1300, y: 500, theta: 0}
  scope:
    ball: {tau_x: 900, tau_y: 250}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 1600, y: 350, theta: 90}
      - receive: {from: tm1}
      - shoot: {target: center}

- id: kick-in-defence-up-the-line
  description: Kick-in in our half; the taker passes up the line to the teammate, who clears forward.
  tags: [set_play, kick_in, pass, clearance, defence]
  set_play: kick_in
  roles: [tm1, tm2]
  problem:
    ball: {x: -1000, y: 1750}
    teammates:
      tm1: {x: -1200, y: 1600, theta: 0}
      tm2: {x: 0, y: 1000, theta: 180}
  scope:
    ball: {tau_x: 900, tau_y: 250}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: 200, y: 1100, theta: 10}
      - receive: {from: tm1}
      - kick: {type: forward}

- id: goal-kick-to-the-wing
  description: Goal kick; the keeper's side passes out to the wing, where the teammate clears upfield.
  tags: [set_play, goal_kick, pass, clearance, defence]
  set_play: goal_kick
  roles: [tm1, tm2]
  problem:
    ball: {x: -2050, y: 650}
    teammates:
      tm1: {x: -2250, y: 600, theta: 0}
      tm2: {x: -900, y: 1200, theta: 180}
  scope:
    ball: {tau_x: 300, tau_y: 300}
  solution:
    tm1:
      - get_ball
      - pass: {to: tm2}
    tm2:
      - go_to: {x: -800, y: 1250, theta: 10}
      - receive: {from: tm1}
      - kick: {type: forward}

- id: penalty-kick-shot
  description: Penalty kick; the taker shoots at the goal from the penalty mark.
  tags: [set_play, penalty, shot, solo]
  set_play: penalty_kick
  mirror: false
  roles: [tm1]
  problem:
    ball: {x: 1800, y: 0}
    teammates:
      tm1: {x: 1550, y: 0, theta: 0}
  scope:
    ball: {tau_x: 300, tau_y: 300}
  solution:
    tm1:
      - get_ball
      - shoot: {target: right}
