%YAML:1.0
---
# A flank that steepens along the route until the rover breaks its limits
# (issue 25): the cross slope rises from 6 deg at the area's near edge to
# 39 deg at its far edge, and the rover drives along it, uphill on its left,
# so its roll grows by about 3.3 deg a metre. With the default centre of
# mass (config/r2d-default.yaml: 45 deg static stability every way, the
# figure NASA/JPL gives for Curiosity's rocker-bogie) the 30 deg tilt limit
# (the same source's fault-protection limit) breaks about 7 m along and the
# 10 deg tip-over margin a metre later; rocks and bedrock on the flank move
# roll and the bogies around that trend. Mostly firm ground (sand beyond
# about 30 deg would not stay on a slope: its angle of repose). Simulate
# seeds 1-3: r2d-sim --scenario FILE --seed N; score with r2d-logtool
# hazard-check.
name: tip-over
resolution: 1.0000000000000000e-02
speed: 1.2000000000000000e-01
turn_rate: 2.9999999999999999e-01
gravity: 9.8100000000000005e+00
soil_softness_scale: 1.
start_x: 6.0000000000000000e-01
start_y: 1.2000000000000000e+00
start_heading: 0.
sensors:
   camera_rate: 6.
   pose_rate: 50.
   chassis_rate: 50.
   depth_noise_k: 1.5000000000000000e-03
   disparity_fb: 3.9399999999999999e+01
   disparity_step: 1.2500000000000000e-01
   dropout: 5.0000000000000001e-03
   pose_pos_sigma: 2.0000000000000000e-02
   pose_att_sigma: 1.7500000000000002e-02
   encoder_sigma: 5.0000000000000001e-03
   encoder_step: 1.6999999999999999e-03
   png: 1
   color: 1
appearance:
   sand: bright_soil
   soil: disturbed_soil
   bedrock: bright_rock
   rock: dark_rock
   dust: bright_soil
   sun_elevation: 35.
   sun_azimuth: 60.
   sky_fraction: 2.9999999999999999e-01
   confounders: 1
areas:
   -
      name: flank
      x0: 0.
      y0: 0.
      size_x: 10.
      size_y: 3.5
      undulation_amp: 3.0000000000000001e-02
      undulation_wavelength: 2.
      slope_x: 0.
      slope_y: 1.0000000000000001e-01
      slope_y_end: 8.0000000000000004e-01
      bedrock_fraction: 3.0000000000000000e-01
      sand_fraction: 5.0000000000000003e-02
      bedrock_roughness: 1.0000000000000000e-02
      patch_scale: 1.
      soil_softness_min: 6.9999999999999996e-01
      soil_softness_max: 1.5000000000000000e+00
      sand_softness_min: 1.
      sand_softness_max: 2.
      ripple_amp: 1.2000000000000000e-02
      ripple_wavelength: 1.4999999999999999e-01
      ripple_direction: 4.0000000000000002e-01
      rock_density: 3.0000000000000000e-01
      rock_min: 2.9999999999999999e-02
      rock_max: 1.0000000000000001e-01
      loose_single_fraction: 2.0000000000000001e-01
      piles: 0
      pile_rocks: 9
      pile_radius: 2.9999999999999999e-01
      pile_loose_probability: 5.9999999999999998e-01
      pile_rock_min: 4.0000000000000001e-02
      pile_rock_max: 8.0000000000000002e-02
route:
   -
      goto: [ 9.1999999999999993e+00, 1.2000000000000000e+00 ]
