# Example parameters of wing_node (every parameter, at its default), for
#   wing_node --ros-args --params-file config/wing_node.yaml
#   ros2 run strainbeam_ros wing_node --ros-args --params-file <share>/config/wing_node.yaml
# An integer is accepted where a double is meant (rate_hz: 100 runs as
# 100.0); an unknown name (a typo such as body_axis) stops the node with a
# "did you mean".  The top-level key is the node name ("/**" matches any
# name and namespace).
/**:
  ros__parameters:
    model_file: ""            # empty: the shipped default wing config/hale_wing.yaml
    rate_hz: 100.0            # Hz: ticks; each advances 1/rate_hz of simulated time
    dt: 0.0025                # s: largest solver step (substeps per tick = ceil(1/(rate_hz dt)))
    rho_inf: 0.9              # generalized-alpha spectral radius, 0..1
    frame_id: base_link       # body frame; follower loads use base_link/<station|member>
    load_timeout: 0.0         # s of wall clock; 0 holds a load until replaced
    publish_clock: false      # true: publish /clock, lockstep at realtime_factor
    realtime_factor: 1.0      # > 1 only with publish_clock
    rerun_mode: "off"         # off | spawn | connect | save | serve (quoted: YAML reads off as false)
    rerun_url: ""             # connect: viewer URL; serve: bind address host:port (default 127.0.0.1:9876)
    rerun_path: ""            # save: .rrd path (default ./strainbeam_<date>-<time>.rrd)
    damping: -1.0             # s: override of every section's damping alpha; < 0 keeps the model's
    max_force: 1000000.0      # N (N/m distributed): larger wrenches are rejected
    max_moment: 1000000.0     # N m (N m/m distributed)
    gauge_noise: 0.0          # strain: white-noise standard deviation on every gauge
    gauge_bias: 0.0           # strain: constant bias on every gauge
    gauge_seed: 0             # 0: fresh random seed
    # gauges: ["tip_upper wing 16.0 0.0 0.06"]   # extra gauges 'name member s y z'
    markers_rate_hz: 20.0     # Hz: RViz markers; 0 disables them
    start_static: false       # true: start and reset at the static equilibrium under gravity
    stop_after: 0.0           # s of simulated time, then exit; 0 runs forever
    newton_tol: 1.0e-6
    newton_max_iter: 12
    # flight stack (docs/node.md "Flight stack")
    body_motion_timeout: 0.5  # s of wall clock without body_imu: back to the model's gravity
    body_axes: FLU            # FLU (REP-103) | FRD (PX4, ArduPilot): axes of body_imu / body_accel
    body_accel_tau: 0.02      # s: low-pass of the differentiated body_imu rate (0: raw)
    max_angular_velocity: 50.0        # rad/s: larger body_imu rates are rejected
    max_angular_acceleration: 1000.0  # rad/s^2 on body_accel
    max_specific_force: 500.0         # m/s^2 on body_imu (about 50 g)
    # air loads, models with 'aero' (docs/node.md "Air loads")
    air_density: -1.0         # kg/m^3; < 0 keeps the model's
    max_airspeed: 200.0       # m/s: larger air_velocity / gust messages are rejected
    min_airspeed: 1.0         # m/s: slower air_velocity (or air velocity with gust) is rejected
    max_flap_deflection: 0.6  # rad on flaps/<name>
    # lockstep and lag (docs/node.md "Lockstep with a flight stack", "Diagnostics")
    lockstep_topic: ""        # "" (timer) | body_imu | body_imu+body_accel: one tick per sample
    lockstep_timeout: 1.0     # s of wall clock without a lockstep sample: diagnostics WARN
    lag_error_s: 1.0          # s behind the driving clock: diagnostics ERROR (WARN above a tick)
    # real-time headroom (docs/node.md "Timing")
    executor: single          # single (rclpy SingleThreadedExecutor) | events (EventsExecutor, for 1 kHz)
    realtime_priority: 0      # 0 off; 1-99: SCHED_FIFO priority of the ticking thread
    # the aircraft in one node (docs/node.md "Aircraft")
    wrench_reference: [0.0, 0.0, 0.0]  # m, body frame: point of body_wrench and the total added_mass
    mass_properties_period: 1.0        # s: inertia[/member] while subscribed; 0: once
    added_mass_period: 0.0             # s: added_mass[/member] while subscribed; 0: once (costly)
    # free flight, models with 'free_flight' (docs/node.md "Free flight")
    flight_mode: prescribed   # prescribed (B given: at rest or body_imu) | free (the node is the vehicle)
    start_trimmed: false      # free: start and reset in trimmed level flight at trim_speed
    start_state: ""           # free: start and reset from a trim state file (strainbeam trim --out)
    trim_speed: 0.0           # m/s: airspeed of the trim; 0: the model's initial speed
    # trim_controls: [elevator]   # free: flaps the trim moves (empty: the trim's default)
    ground_altitude: 0.0      # m, up in odom: below it (B or any node) the node holds and reports
