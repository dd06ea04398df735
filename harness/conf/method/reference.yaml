# The frozen contact-blind reference alone (stands where the paper's OpenVLA-OFT stands).
name: reference
