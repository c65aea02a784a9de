"""The domain's pure parts: the ball model, walking, the GameController's packets."""
