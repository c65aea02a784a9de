"""The coach's tools: trying a play, which plays fail and why, where plays are missing."""
