name: goalkeeper_block_raw_dqn
description: >-
  goalkeeper_block_raw_er_q_learning's task and budget with the ER learner's Q-function an MLP
  (DQN: experience replay and a target network, Mnih et al. 2015) instead of a tile coding: a
  general approximator over the camera pipeline's raw estimate (ball position and velocity) and
  the keeper's encoder, no feature built from the interception geometry. Two voltages
  (bang-bang, +-12 V). Every transition is also learned as its mirror image about the
  table's centre line (ball_y, ball_vy, the keeper's angle and rate and the voltage change
  sign): the task is symmetric about it. Trained on the camera's projection mode, evaluated
  on rendered frames, 300 shots. Results: docs/results_goalkeeper.md
  (python -m rlbench.bench.experiment_seeds).
seed: 0
task:
  domain: goalkeeper
  name: block
  kwargs: {perception: projected}
controller:
  name: er_q_learning_approx
  params:
    box:   # the network's input scaling: ball_x, ball_y (m), ball_vx, ball_vy (m/s), keeper angle (rad), rate (rad/s)
      low: [0.0, -0.35, -3.2, -1.2, -1.1, -15.0]
      high: [1.2, 0.35, 0.0, 1.2, 1.1, 15.0]
      periodic: [false, false, false, false, false, false]
    approximator: {kind: network, hidden: [64, 64]}
    actions: {kind: equidistant, count: 2}
    learning_rate: 0.001         # Adam
    exploration: {kind: epsilon_greedy, epsilon: {start: 0.2, decay: 0.995, floor: 0.02, per: trial}}
    replays_per_step: 63         # a minibatch of 64 per step
    buffer_size: 50000
    target_update_every: 100
    mirror: [1, -1, 1, -1, -1, -1]   # the signs of the six entries above about the centre line y = 0
    snapshot_axes: [ball_y, keeper_angle]
training:
  episodes: 300
  eval_every: 100
  checkpoint_every: 100
evaluation:
  episodes: 100
  task_kwargs: {perception: rendered}
recording:
  enabled: false
video:
  enabled: false
success:
  hold_seconds: 0.02     # one control step: the episode's last state (block or out, not goal)
  metric: success_rate   # >= 0.925 <=> >= 68 of the 75 on-target shots blocked
  threshold: 0.925
