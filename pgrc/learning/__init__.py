"""Learning: the layered learner and what it decides — layers and sessions, the plan, where a session
starts, contiguity, exact relevance, the race and the hand-over, the re-evaluation at the end."""
