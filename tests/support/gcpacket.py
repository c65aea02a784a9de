"""The GameController's packets built byte by byte from the layout of RoboCupGameControlData.h (struct version
18): offsets as the C structs lay them out, little-endian, no padding; never with casecoord's own encoder."""

from __future__ import annotations

# RoboCupGameControlData: offsets of its fields
HEADER, VERSION, PACKET_NUMBER, PLAYERS_PER_TEAM, COMPETITION_PHASE, COMPETITION_TYPE = 0, 4, 5, 6, 7, 8
GAME_PHASE, STATE, SET_PLAY, FIRST_HALF, KICKING_TEAM, SECS_REMAINING, SECONDARY_TIME = 9, 10, 11, 12, 13, 14, 16
TEAMS, TEAM_SIZE = 18, 50
# TeamInfo: offsets within it
TEAM_NUMBER, FIELD_COLOUR, GOALKEEPER_COLOUR, GOALKEEPER, SCORE, PENALTY_SHOT = 0, 1, 2, 3, 4, 5
SINGLE_SHOTS, MESSAGE_BUDGET, PLAYERS = 6, 8, 10


def packet(state: int = 3, set_play: int = 0, number: int = 7, kicking: int = 1, secs: int = 431,
           secondary: int = -3, ours: int = 1, theirs: int = 42, budget: int = 1187,
           penalties: dict[int, tuple[int, int]] | None = None, score: tuple[int, int] = (2, 1)) -> bytearray:
    """A version-18 packet of 118 bytes, field by field."""
    b = bytearray(118)
    b[HEADER:HEADER + 4] = b"RGme"
    b[VERSION] = 18
    b[PACKET_NUMBER] = number
    b[PLAYERS_PER_TEAM] = 7
    b[COMPETITION_PHASE] = 1
    b[COMPETITION_TYPE] = 0
    b[GAME_PHASE] = 0
    b[STATE] = state
    b[SET_PLAY] = set_play
    b[FIRST_HALF] = 1
    b[KICKING_TEAM] = kicking
    b[SECS_REMAINING:SECS_REMAINING + 2] = secs.to_bytes(2, "little", signed=True)
    b[SECONDARY_TIME:SECONDARY_TIME + 2] = secondary.to_bytes(2, "little", signed=True)
    for k, (team, goals) in enumerate(((ours, score[0]), (theirs, score[1]))):
        o = TEAMS + k * TEAM_SIZE
        b[o + TEAM_NUMBER] = team
        b[o + FIELD_COLOUR] = 0 if k == 0 else 1
        b[o + GOALKEEPER_COLOUR] = 4
        b[o + GOALKEEPER] = 1
        b[o + SCORE] = goals
        b[o + PENALTY_SHOT] = 0
        b[o + SINGLE_SHOTS:o + SINGLE_SHOTS + 2] = (0).to_bytes(2, "little")
        b[o + MESSAGE_BUDGET:o + MESSAGE_BUDGET + 2] = budget.to_bytes(2, "little")
        if k == 0:
            for player, (penalty, secs_left) in (penalties or {}).items():
                b[o + PLAYERS + 2 * (player - 1)] = penalty
                b[o + PLAYERS + 2 * (player - 1) + 1] = secs_left
    return b
