"""The search itself: the paper's GA and the generation loop that drives it."""
