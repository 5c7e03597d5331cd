"""The spin-axis kick of one perigee pass: the integral of Eq. (52) and its checks."""
