name: rotary_pendulum_swingup_er_q_learning
description: >-
  The headline learner on the QUBE-Servo 2 Furuta pendulum: approximate Q-learning with experience
  replay on a 4-D triangular fuzzy partition over (theta, alpha, theta_d, alpha_d) in
  [-pi, pi)^2 x [-30, 30]^2 rad/s with 9x21x9x21 equidistant cores (30 240 MFs, 16 active per
  state; the fuzzy Q-iteration experiment's shape), 5 voltages logarithmically spaced around 0
  ({-10, -2.4, 0, 2.4, 10} V), normalised gradient TD steps (Q at a sample moves by alpha x delta),
  alpha 0.2, 20 uniform replays per step from a 100 000-transition database, a target copy of the
  parameters refreshed every 1 000 steps (without it Q diverges after ~375 episodes), epsilon-greedy
  0.1, gamma 0.99. Training episodes are 5 s from hanging. Task kwargs: the low-damping public
  parameter set (the workbook's damping cannot swing up within 10 V; see
  rotary_pendulum_swingup_energy_lqr.yaml). The run delivers the policy of its best evaluation
  (mean return over 3 episodes, every 25 episodes), judged again on 3 fresh episodes
  (training.final_policy: best): the linear learner does not settle, its greedy policy meets the
  region at some evaluations and misses it at the next. Measured (docs/results_approximate.md):
  seed 0 swings up from ~350 episodes; its best evaluation (episode 450) meets the task's whole
  region (pendulum within 0.1 rad, arm within 0.5 rad, last second) on fresh episodes: success
  true after 600 episodes, 226-558 s wall on the shared 2 cores. Seeds 1 and 2 swing up and
  hold the pendulum within 0.07 rad too, but their best policies park the arm 0.52-0.81 rad off
  centre: success false (1 of 3 seeds meets the whole region; 3 of 3 the pendulum's part).
seed: 0
task:
  domain: rotary_pendulum
  name: swingup
  kwargs: {arm_damping: 0.00027, pendulum_damping: 0.00005}
controller:
  name: er_q_learning_approx
  params:
    approximator: {kind: triangular, cores: [9, 21, 9, 21]}
    actions: {kind: log, count: 5}
    learning_rate: 0.2
    normalised_step: true
    replays_per_step: 20
    target_update_every: 1000
    buffer_size: 100000
    exploration: {kind: epsilon_greedy, epsilon: 0.1}
    snapshot_axes: [pendulum_angle, pendulum_velocity]
training:
  episodes: 600
  eval_every: 25
  checkpoint_every: 25
  final_policy: best     # the policy of the best evaluation, judged again on fresh episodes
evaluation:
  episodes: 3
recording:
  enabled: true
  every: 25
video:
  enabled: true
  episodes: 1
  camera: overview
  width: 480
  height: 360
success:
  hold_seconds: 1.0    # the task's success region (|alpha| < 0.1 rad, |theta| < 0.5 rad) for the whole last second
  metric: success_rate
  threshold: 1.0
