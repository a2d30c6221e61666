"""What a motion is: four keyframes and their durations, the one timeline every player
plays, and the paper's 416-bit genome that encodes it."""
