# The paper's protocol: the suite's own count (100 episodes per simulated task, 20 trials
# per physical task).
name: full
episodes: null
