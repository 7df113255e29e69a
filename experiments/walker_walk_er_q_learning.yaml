name: walker_walk_er_q_learning
description: >-
  Approximate Q-learning with experience replay (controllers/approximate/er_q_learning.py,
  registered er_q_learning_approx) on the LEO-like planar biped, on the source learner's
  features: hashed tile coding with 16 tilings over the source's symmetric state (torso, stance
  and swing hip and knee angles and rates; the task's `symmetric_hips_knees` observation, the
  same tile widths as walker_walk_sarsa_lambda.yaml), 7 voltage levels for each of the three
  learned joints (343 actions; stance hip, swing hip, swing knee), the task's fixed loops holding
  the shoulder, the stance knee and the ankles. alpha 0.2 as a normalised step (the fraction of
  the TD error corrected at the visited pair, as SARSA's), 10 uniform replays per step from a
  50,000-transition database, epsilon 0.05, gamma 0.9962. The learner keeps one parameter
  column per action (no tile sharing between neighbouring voltages, unlike SARSA's joint
  coding). Hash memory 4096: chosen when the step was still dense in features x actions (60 ms
  per step); the step is sparse now (0.6 ms, docs/results_approximate.md). Measured
  (docs/results_walker.md): with memory 65536 it does not walk after 1.21 h either. Learns from
  scratch.
seed: 0
task:
  domain: walker
  name: walk
  kwargs: {observation: symmetric_hips_knees, actuation: learned, extras: false}
controller:
  name: er_q_learning_approx
  params:
    box:
      low: [-1.0, -0.785398163397448, -0.785398163397448, -2.617993877991494, -2.617993877991494, -15, -30, -30, -30, -30]
      high: [1.0, 2.548180707911721, 2.548180707911721, 0.034906585039887, 0.034906585039887, 15, 30, 30, 30, 30]
      periodic: [false, false, false, false, false, false, false, false, false, false]
    approximator: {kind: tiles, tiles: [14, 12, 12, 10, 10, 6, 6, 6, 6, 6], tilings: 16, memory: 4096}
    actions: {kind: equidistant, count: 7}
    learning_rate: 0.2
    normalised_step: true
    gamma: 0.9962
    replays_per_step: 10
    buffer_size: 50000
    exploration: {kind: epsilon_greedy, epsilon: 0.05}
    snapshot_axes: [hip_stance_angle, hip_swing_angle]
training:
  episodes: 300
  eval_every: 100
  checkpoint_every: 100
evaluation:
  episodes: 1
recording:
  enabled: true
  every: 100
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
