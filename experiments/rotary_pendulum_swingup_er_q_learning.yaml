name: rotary_pendulum_swingup_er_q_learning
description: >-
  The headline learner on the QUBE-Servo 2 Furuta pendulum swing-up: approximate Q-learning with
  experience replay and a target copy of the parameters, on a 4-D triangular fuzzy partition
  (5x9x5x9 cores, logarithmically dense near upright and at rest) with 7 voltages
  {0, +-1, +-3, +-10} V. Every 16 steps the 16 new transitions and 20 replayed ones for each take
  one batched gradient TD step (overlap: compounded); each replayed target is its 8-step return
  (n_step: 8). The learner discounts with gamma 0.995 (the task's reward and success region
  unchanged; the task's own discount is 0.99); epsilon and alpha decay per episode. Every
  transition is also learned as its mirror image (all four entries and the voltage change sign:
  the Furuta pendulum's dynamics are odd and its reward and region even). The
  low-damping public parameter set. The run evaluates after every episode; once an evaluation
  meets the whole success region and the same policy meets the region shrunk to 0.8 of its size
  on 10 more fresh episodes, training ends (training.stop_when_solved, confirmation_margin) and
  the run delivers that latest policy, judged again on fresh episodes in the task's own region.
  Results: docs/results_rotary_pendulum.md.
seed: 0
task:
  domain: rotary_pendulum
  name: swingup
  kwargs: {arm_damping: 0.00027, pendulum_damping: 0.00005}
controller:
  name: er_q_learning_approx
  params:
    approximator: {kind: triangular, cores: [5, 9, 5, 9], spacing: log}     # 4x8x5x9 = 1 440 MFs (both angles periodic)
    actions: {kind: values, values: [-10, -3, -1, 0, 1, 3, 10]}            # finer near 0 than 5 log-spaced (+-2.4, +-10 V)
    gamma: 0.995           # the learner's; the task's reward, discount (0.99) and region are unchanged
    learning_rate: {start: 0.2, decay: 0.992, per: trial, floor: 0.05}
    normalised_step: true
    replays_per_step: 20
    update_every: 16
    overlap: compounded
    n_step: 8
    target_update_every: 1000
    mirror: [-1, -1, -1, -1]   # arm angle, pendulum angle, their rates: the mirror image of a transition is one
    buffer_size: 100000
    exploration: {kind: epsilon_greedy, epsilon: {start: 0.1, decay: 0.984, per: trial, floor: 0.01}}
    snapshot_axes: [pendulum_angle, pendulum_velocity]
training:
  episodes: 600
  eval_every: 1
  checkpoint_every: 25
  stop_when_solved: 10   # an evaluation met the region, and the same policy on 10 more fresh episodes: training ends
  confirmation_margin: 0.8   # ... those 10 judged inside the region shrunk to 0.8 (|alpha| < 0.08 rad, |theta| < 0.4 rad)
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
