name: walker_walk_dqn
description: >-
  Approximate Q-learning with experience replay (er_q_learning_approx) on the LEO-like planar
  biped, from scratch, with the Q-function an MLP (DQN: replayed minibatches and a target
  network, Mnih et al. 2015): the source learner's state (torso, stance and swing hip, stance
  and swing knee, angles and rates), 7 voltage levels on each of stance hip, swing hip and swing
  knee (343 actions, one output each), the source's reward. Double Q-learning targets over
  3-step returns; the learner discounts by 0.99 (a 3.3 s horizon at 30 Hz); epsilon decays per
  trial from 0.2 to 0.02 (1 % a trial). Results: docs/results_walker.md.
seed: 0
task:
  domain: walker
  name: walk
  kwargs: {observation: symmetric_hips_knees, actuation: learned, extras: false}
controller:
  name: er_q_learning_approx
  params:
    box:   # the network's input scaling: angles (rad) then rates (rad/s), as walker_walk_er_q_learning's
      low: [-1.0, -0.785398163397448, -0.785398163397448, -2.617993877991494, -2.617993877991494, -15, -30, -30, -30, -30]
      high: [1.0, 2.548180707911721, 2.548180707911721, 0.034906585039887, 0.034906585039887, 15, 30, 30, 30, 30]
      periodic: [false, false, false, false, false, false, false, false, false, false]
    approximator: {kind: network, hidden: [256, 256]}
    actions: {kind: equidistant, count: 7}
    learning_rate: 0.0005        # Adam
    reward_scale: 0.01           # rewards of -1 a step, -125 a fall, +300 per m of foot progress
    gamma: 0.99
    n_step: 3
    double_q: true
    target_update_every: 1000
    replays_per_step: 63         # a minibatch of 64 per step
    buffer_size: 200000
    exploration: {kind: epsilon_greedy, epsilon: {start: 0.2, decay: 0.99, floor: 0.02, per: trial}}
    snapshot_axes: [hip_stance_angle, hip_swing_angle]
training:
  episodes: 600
  eval_every: 25
  checkpoint_every: 100
evaluation:
  episodes: 1
recording:
  enabled: true
  every: 250
video:
  enabled: true
  episodes: 1
  camera: overview
  width: 480
  height: 360
success:
  hold_seconds: 0.03     # one control step: the trial's last state, i.e. a full 25 s trial without a fall
  metric: success_rate   # ... at a mean forward speed >= the task's success_speed (0.1 m/s)
  threshold: 1.0
