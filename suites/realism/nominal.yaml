# The ideal simulated robot: control at the simulator config's rate, sensing at the same
# rate, no latency, no sensor noise. The univtac suite's profile.
name: nominal
