%YAML:1.0
---
# The first three legs of the train preset's route (its rocky area only, 51 s at
# 50 Hz): a short run for studies of how the fit scales with few, short logs
# (issue 22). Simulate several seeds, e.g. 11-14: r2d-sim --scenario FILE --seed N.
name: short-train
resolution: 1.0000000000000000e-02
speed: 1.2000000000000000e-01
turn_rate: 2.9999999999999999e-01
gravity: 9.8100000000000005e+00
soil_softness_scale: 1.
start_x: 5.9999999999999998e-01
start_y: 1.6500000000000001e+00
start_heading: 0.
sensors:
   camera_rate: 3.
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
areas:
   -
      name: rocky
      x0: 0.
      y0: 0.
      size_x: 5.
      size_y: 5.
      undulation_amp: 5.9999999999999998e-02
      undulation_wavelength: 2.
      slope_x: 0.
      slope_y: 0.
      bedrock_fraction: 4.5000000000000001e-01
      sand_fraction: 8.0000000000000002e-02
      bedrock_roughness: 1.0000000000000000e-02
      patch_scale: 1.
      soil_softness_min: 6.9999999999999996e-01
      soil_softness_max: 1.5000000000000000e+00
      sand_softness_min: 8.0000000000000004e-01
      sand_softness_max: 2.
      ripple_amp: 1.2000000000000000e-02
      ripple_wavelength: 1.4999999999999999e-01
      ripple_direction: 4.0000000000000002e-01
      rock_density: 6.9999999999999996e-01
      rock_min: 2.9999999999999999e-02
      rock_max: 1.4000000000000001e-01
      loose_single_fraction: 1.0000000000000001e-01
      piles: 1
      pile_rocks: 9
      pile_radius: 2.9999999999999999e-01
      pile_loose_probability: 2.9999999999999999e-01
      pile_rock_min: 4.0000000000000001e-02
      pile_rock_max: 8.0000000000000002e-02
   -
      name: sandy
      x0: 7.
      y0: 0.
      size_x: 5.
      size_y: 5.
      undulation_amp: 4.0000000000000001e-02
      undulation_wavelength: 2.
      slope_x: 0.
      slope_y: 0.
      bedrock_fraction: 5.0000000000000003e-02
      sand_fraction: 5.9999999999999998e-01
      bedrock_roughness: 1.0000000000000000e-02
      patch_scale: 1.
      soil_softness_min: 6.9999999999999996e-01
      soil_softness_max: 1.5000000000000000e+00
      sand_softness_min: 1.
      sand_softness_max: 2.5000000000000000e+00
      ripple_amp: 1.4999999999999999e-02
      ripple_wavelength: 1.4999999999999999e-01
      ripple_direction: 4.0000000000000002e-01
      rock_density: 1.4999999999999999e-01
      rock_min: 2.9999999999999999e-02
      rock_max: 1.4000000000000001e-01
      loose_single_fraction: 4.0000000000000002e-01
      piles: 1
      pile_rocks: 9
      pile_radius: 2.9999999999999999e-01
      pile_loose_probability: 6.9999999999999996e-01
      pile_rock_min: 4.0000000000000001e-02
      pile_rock_max: 8.0000000000000002e-02
   -
      name: piles
      x0: 14.
      y0: 0.
      size_x: 5.
      size_y: 5.
      undulation_amp: 5.0000000000000003e-02
      undulation_wavelength: 2.
      slope_x: 0.
      slope_y: 0.
      bedrock_fraction: 1.4999999999999999e-01
      sand_fraction: 2.0000000000000001e-01
      bedrock_roughness: 1.0000000000000000e-02
      patch_scale: 1.
      soil_softness_min: 6.9999999999999996e-01
      soil_softness_max: 1.5000000000000000e+00
      sand_softness_min: 8.0000000000000004e-01
      sand_softness_max: 2.
      ripple_amp: 1.2000000000000000e-02
      ripple_wavelength: 1.4999999999999999e-01
      ripple_direction: 4.0000000000000002e-01
      rock_density: 2.9999999999999999e-01
      rock_min: 2.9999999999999999e-02
      rock_max: 1.4000000000000001e-01
      loose_single_fraction: 1.4999999999999999e-01
      piles: 5
      pile_rocks: 10
      pile_radius: 2.9999999999999999e-01
      pile_loose_probability: 5.9999999999999998e-01
      pile_rock_min: 4.0000000000000001e-02
      pile_rock_max: 8.0000000000000002e-02
      pile_sites: [ 2.2500000000000000e+00, 1.6500000000000001e+00,
          3.7500000000000000e+00, 1.6500000000000001e+00,
          1.5000000000000000e+00, 3.3500000000000001e+00 ]
route:
   -
      goto: [ 5.9999999999999998e-01, 1.6500000000000001e+00 ]
   -
      goto: [ 4.4000000000000004e+00, 1.6500000000000001e+00 ]
   -
      goto: [ 4.4000000000000004e+00, 3.3500000000000001e+00 ]
