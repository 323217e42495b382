# expect: missing_trajectory.yaml:2:1: trajectory: Field required
name: missing_trajectory
duration: 10.0
