# The physical suite's profile (the paper's physical-robot study, Supplementary): its
# conditions, so the protocol that could drive a real robot runs under them here.
name: physical
control_hz: 10           # policy actions per second
sensing_hz: 30           # tactile frames (and engine control periods) per second
latency_s: 0.033         # actuation delay: one sensing period (rounded to whole periods)
ee_noise_m: 0.0001       # proprioceptive noise on the end-effector position a policy sees
tactile_image_noise: 2.0 # 0..255 units on the tactile images
marker_noise_px: 0.3     # tracked-marker noise, pixels
