"""The revolution loop: ensemble state, one perigee step per pass, the records."""
