%YAML:1.0
# r2d default configuration: a Mawson-like six-wheel rocker-bogie rover with a
# Kinect-like depth camera on its mast, tilted 25 degrees down.
# Units: metres, seconds, radians. Frames: body x forward, y left, z up; the
# body origin is the midpoint of the two rocker pivots (the differential axis).
# Every field is required; see README.md "Configuration reference".
---
rover:
  wheel_radius: 0.06          # m
  wheel_width: 0.05           # m
  wheel_contact: "rim"        # how DEM-Kin rests a wheel on the cells: rim (the wheel's rim) or patch (a flat patch, as before)
  half_track: 0.28            # m, body centre to each wheel's mid-plane
  # Joint and axle positions at the nominal pose (flat ground, all joints 0),
  # x along the body, z relative to the rocker pivot.
  front_wheel_x: 0.30         # m, front axle (on the rocker)
  bogie_pivot_x: -0.12        # m
  bogie_pivot_z: -0.07        # m
  middle_wheel_x: 0.02        # m, bogie front axle
  rear_wheel_x: -0.26         # m, bogie rear axle
  axle_z: -0.16               # m, every axle at the nominal pose
  body_length: 0.50           # m, belly footprint (centred on the body origin)
  body_width: 0.36            # m
  belly_z: -0.05              # m, underside of the body
  mass: 25.0                  # kg
  # Centre of mass in the body frame, for the tip-over margin: where it gives this
  # geometry the 45 deg static stability in every direction that NASA/JPL states
  # for Curiosity's rocker-bogie (MSL "Rover: Wheels and Legs"); measure it on the rover.
  com_xyz: [ 0.02, 0.0, 0.06 ]  # m
camera:
  width: 640                  # px
  height: 480                 # px
  fx: 525.0                   # px
  fy: 525.0                   # px
  cx: 319.5                   # px
  cy: 239.5                   # px
  metres_per_unit: 0.001      # m per depth count
  min_range: 0.5              # m, nearest usable depth
  max_range: 4.5              # m, farthest usable depth
  rate: 30.0                  # Hz, nominal frame rate
  # Camera mount in the body frame: position and roll/pitch/yaw (Z-Y-X) of a
  # frame with x along the optical axis, y left, z up. Positive pitch looks down.
  mount_xyz: [ 0.20, 0.0, 0.70 ]
  mount_rpy: [ 0.0, 0.4363, 0.0 ]
map:
  resolution: 0.05            # m, grid cell edge
  size_cells: 256             # cells along each side (256 x 0.05 = 12.8 m)
  pose_max_gap: 0.1           # s, widest pose gap a depth frame may be interpolated across
  depth_noise_k: 0.0015       # depth noise sigma = k * Z^2 (m), Kinect-like
  publish_rate: 2.0           # Hz, elevation map messages; 0 = none
  publish_cells: 160          # side of the published window (160 x 0.05 = 8 m)
  max_fusion_rate: 10.0       # Hz, depth frames fused at most; faster frames are skipped and counted; 0 = every frame
  registration:               # each frame's height/tilt offset against the map, removed before fusing
    enabled: 1
    stride: 4                 # px, subsample of the frame for the estimate
    iterations: 3             # Gauss-Newton steps
    min_points: 300           # overlapping points needed to try
    min_cell_count: 3         # observations a map cell needs to be a reference
    max_cell_std: 0.02        # m, largest std of a reference cell
    max_posterior_ratio: 0.5  # refuse unless the overlap cuts the pose's std to this share along every direction
    max_offset_sigma: 4.0     # refuse offsets beyond this many pose standard deviations
    max_range: 3.0            # m, depth beyond which points take no part in the estimate
    tilt_gain: 0.9            # share of the estimated tilt applied
    height_gain: 0.9          # share of the estimated height offset applied (the map's level drifts)
headings:
  bins: 32                    # heading discretisation of 2*pi
channels:
  depth: R2D_DEPTH
  pose: R2D_POSE
  chassis: R2D_CHASSIS
  color: "R2D_COLOR"          # colour frames registered to depth (optional key; "" = a depth-only rover)
  elevation: R2D_ELEVATION
  traversability: R2D_TRAVERSABILITY
  query: R2D_POSE_QUERY
  reply: R2D_POSE_REPLY
  status: R2D_STATUS
  truth: R2D_SIM_TRUTH
onboard:
  # ttl=0 keeps traffic on this host; recv_buf_size lets a whole depth frame
  # (hundreds of UDP fragments) queue in the kernel (see README, LCM notes).
  lcm_url: "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
  # Depth and colour frames on a provider of their own (another port: its own
  # socket, kernel buffer and receive thread), so that a flood of frames cannot
  # crowd out poses, encoders and queries; "" = on lcm_url with the rest.
  image_lcm_url: ""           # depth and colour frames' own LCM URL ("" = lcm_url; optional key)
  status_period: 1.0          # s
  pose_rate: 50.0             # Hz, nominal rate of the pose stream
  chassis_rate: 50.0          # Hz, nominal rate of the encoder stream
  max_time_jump: 5.0          # s, a utime further ahead of the last one is refused once
  reanchor_after: 10          # a stream this many messages in a row older than its last is re-anchored (a clock stepped back; optional key, 0 = never)
  max_depth_width: 1280       # px, larger frames are rejected
  max_depth_height: 1024      # px
  max_query_poses: 1000       # poses per pose query
  memory_budget_mb: 256       # MB; r2d-onboard refuses to start if its buffers need more
  refresh_nice: 10            # nice of the live refresh thread (0-19): the inputs stay at the process's own
traversability:
  region_cells: 120           # cells, side of the region kept ahead of the rover (120 x 0.05 = 6 m)
  ahead: 2.5                  # m, region centre ahead of the rover along its heading
  refresh_rate: 1.0           # Hz, region recomputed and published; 0 = never
  publish_stride: 2           # publish every 2nd cell in x and y (10 cm)
  publish_heading_stride: 2   # and every 2nd heading bin (16 of 32)
  max_pose_age: 0.5           # s, predictions resting on an older pose are flagged stale
  reuse_tolerance: 0.02       # a node whose R2D-TTE inputs all moved less than this many input std keeps its correction
  height_tolerance: 0.002     # m, the region recomputes what depends on a map cell once its height moved more than this
  appearance_reuse_tolerance: 0.25  # as reuse_tolerance, for the appearance descriptors (optional key; appearance models)
  bound_confidence: 0.95      # published bounds hold the truth this often (0.95 or 0.99; the model's calibration; optional key)
  bound_kind: "worst_ground"  # "worst_ground": that often on each kind of ground; "marginal": over ground mixed as in training (optional key)
# What the rover must not exceed at a pose; a verdict checks each pose's bounds
# against them (optional section and keys; these are assumed values: set them
# from the vehicle).
limits:
  max_tilt: 0.5236            # rad, body z from vertical (30 deg)
  max_bogie: 0.6              # rad, |bogie angle| either way
  max_rocker: 0.35            # rad, |rocker angle| (the differential's; rocker_diff = 2x)
  min_clearance: 0.03         # m, belly over the terrain under it
  min_tip_margin: 0.1745      # rad, static tip-over margin (10 deg)
model:
  path: ""                    # model directory; "" runs rigid predictions only
  inputs: "paper"             # the inputs a model takes: "paper" (the paper's) or "extended" (+ terrain descriptors)
experience:
  enabled: 1                  # learn from the rover's own wheels (needs a model with an experience kernel)
  site: 0.1                   # m, cell of an experience site
  sectors: 8                  # heading sectors per cell (45 degrees)
  neighbours: 16              # sites a prediction is conditioned on, at most
  spacing: 0.02               # m of travel between driven states taken in
  world_frame: "local"        # the frame poses are in; saved experience of another frame is refused
  path: ""                    # file the experience is saved to at shutdown and loaded from at start-up; "" = none
  appearance: 1               # also by the ground's look (optional key; used with channels.color and a model that learnt it; saved to PATH.appearance)
  appearance_prototypes: 64   # looks held at most; when full, the two most alike merge (optional key)
  appearance_max_count: 200   # states a look remembers; older ones fade (optional key)
