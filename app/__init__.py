"""The session runner: `python app/main.py` runs one session and records what the robot believed and did."""
