"""The first-version system (thesis §3.3): a centralised learning/evolution agent that
chooses the team's cooperation strategy with Q-learning and a genetic algorithm, and the
sweeping action."""
