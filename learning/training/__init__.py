"""The compiled trainer (thesis §3.4.4, §4.3): the round loop, the team state it runs on, the
thesis protocol, its variants and parameter studies, and the reports of its results."""
