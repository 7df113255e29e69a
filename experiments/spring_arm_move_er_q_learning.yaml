name: spring_arm_move_er_q_learning
description: >-
  Online approximate Q-learning with experience replay on the resonating spring arm's move from
  -0.85 to 0.85 rad (the task of Busoniu's lecture "Overview of reinforcement learning"): Q linear
  in a 21x15 triangular fuzzy partition, the torques {-2, 0, 2} N m, 40 uniform replays after
  every step, alpha 0.5, epsilon-greedy from 0.3 decaying by 0.8 per trial to 0.02. Compared
  with fitted Q-iteration, an LQR and Stable-Baselines3 in docs/results_spring_arm.md.
seed: 0
task:
  domain: spring_arm
  name: move
  kwargs: {}
controller:
  name: er_q_learning_approx
  params:
    approximator: {kind: triangular, cores: [21, 15]}
    actions: {kind: values, values: [-2.0, 0.0, 2.0]}
    learning_rate: 0.5
    exploration: {kind: epsilon_greedy, epsilon: {start: 0.3, decay: 0.8, floor: 0.02, per: trial}}
    replays_per_step: 40
    buffer_size: 20000
training:
  episodes: 200
  eval_every: 20
  checkpoint_every: 50
evaluation:
  episodes: 3
recording:
  enabled: true
  every: 20
video:
  enabled: true
  episodes: 1
  camera: overview
  width: 480
  height: 360
success:
  hold_seconds: 1.0    # in the goal's success region (|alpha - 0.85| < 0.1 rad, |alpha_d| < 2.5 rad/s) for the last second
  metric: success_rate
  threshold: 1.0
