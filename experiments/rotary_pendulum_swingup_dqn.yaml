name: rotary_pendulum_swingup_dqn
description: >-
  DQN (Mnih et al. 2015) on the QUBE-Servo 2 Furuta pendulum swing-up: an MLP 64x64 from cos and
  sin of both angles and scaled rates to the Q-values of 5 voltages logarithmically spaced around
  0, with experience replay and a target network. Every transition is also learned as its
  mirror image (all four state entries and the voltage change sign: the Furuta pendulum's
  dynamics are odd and its reward and region even). The low-damping public parameter set (see
  rotary_pendulum_swingup_energy_lqr.yaml). The network counterpart of the linear ER learner
  and, like it, evaluated after every episode: once an evaluation meets the whole success region
  and the same policy meets it on 10 more fresh episodes, training ends and the run delivers
  that latest policy, judged again on fresh episodes (docs/results_rotary_pendulum.md).
seed: 0
task:
  domain: rotary_pendulum
  name: swingup
  kwargs: {arm_damping: 0.00027, pendulum_damping: 0.00005}
controller:
  name: er_q_learning_approx
  params:
    approximator: {kind: network, hidden: [64, 64]}
    actions: {kind: log, count: 5}
    learning_rate: 0.001
    replays_per_step: 31
    buffer_size: 100000
    target_update_every: 500
    mirror: [-1, -1, -1, -1]   # arm angle, pendulum angle, their rates: the mirror image of a transition is one
    warmup_steps: 1000
    reward_scale: 0.01
    exploration: {kind: epsilon_greedy, epsilon: 0.1}
    snapshot_axes: [pendulum_angle, pendulum_velocity]
training:
  episodes: 300
  eval_every: 1
  checkpoint_every: 25
  stop_when_solved: 10   # an evaluation met the region, and the same policy on 10 more fresh episodes: training ends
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
