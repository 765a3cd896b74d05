"""The frame's maths (numpy, no GL): where everything is at time t, and what it looks like."""
