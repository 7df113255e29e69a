name: dcsc_pendulum_swingup_online_lspi
description: >-
  Online LSPI on the DC-motor pendulum (the lectures' "real-time learning control" demo: an
  approximator like offline LSPI's but 11x11 RBFs; algorithm: Busoniu, Ernst, De Schutter &
  Babuska, ACC 2010). From the ApproxRL toolbox's online LSPI demo (pi_demo, "Online LSPI for
  the inverted pendulum"): 11x11 equidistant normalised RBFs over (alpha, alpha_d) of radius one
  grid spacing, the angle axis not wrapped (centres at -pi and +pi), 3 actions {-3, 0, 3} V,
  1.5 s trials from random states, 120 s of simulated interaction (80 trials), exploration
  decaying from 1 (the demo: to 0.05 at 120 s, policy improved every 30 transitions). Project settings: the policy improved every 10 transitions,
  epsilon-greedy decaying per step from 1 to a floor of 0.1 (reached after 60 s); each transition
  also learned mirrored, (-x, -u, r, -x'), exact by the pendulum's symmetry; one trial in five
  on average starts hanging (the toolbox's 'randfixed' reset starts one in every resetper at its
  fixed state). Every 2 trials (3 s of interaction) the greedy policy is judged, only observed,
  on the full 3 s task from hanging, which asks for the task's region over the last second; the
  run delivers the best evaluated policy.
seed: 0
task:
  domain: dcsc_pendulum
  name: swingup
  kwargs: {time_limit: 1.5, random_start: true, hanging_probability: 0.2}
controller:
  name: online_lspi
  params:
    approximator: {kind: rbf, centres: [11, 11]}
    box: {low: [-3.141592653589793, -47.12388980384689], high: [3.141592653589793, 47.12388980384689],
          periodic: [false, false]}   # centres at -pi and +pi, as the toolbox's grid; the task wraps alpha to [-pi, pi) itself
    actions: {kind: values, values: [-3.0, 0.0, 3.0]}
    update_every: 10
    exploration: {kind: epsilon_greedy, epsilon: {start: 1.0, decay: 0.99981, floor: 0.1, per: step}}
    mirror: true         # learn (-x, -u, r, -x') too: the pendulum's dynamics are odd and its cost even
    snapshot_axes: [pendulum_angle, pendulum_velocity]
training:
  episodes: 80
  eval_every: 2
  checkpoint_every: 20
  final_policy: best   # online LSPI's greedy policy keeps changing: deliver the best evaluated one
evaluation:
  episodes: 1          # the evaluation task starts exactly hanging: every evaluation episode is the same
  task_kwargs: {time_limit: 3.0, random_start: false, hanging_probability: 0.0}
recording:
  enabled: true
video:
  enabled: true
  episodes: 1
  camera: overview
  width: 480
  height: 360
success:
  hold_seconds: 1.0    # the task's success region (|alpha| < 0.1 rad, |alpha_d| < 1 rad/s) for the last second of the 3 s evaluation
  metric: success_rate
  threshold: 1.0
