"""Drive agents on envs: single runs, evaluations, and (later) the leaderboard."""
