# The privileged scripted expert: checks that every task is solvable; makes demonstrations.
name: expert
