# drill_twin 0.1.0 configuration: a ROS 2 params file, for the node(s) /**/rig_follower.
# Every key is documented in docs/MODEL.md; units are SI unless the name says otherwise.
/**/rig_follower:
  ros__parameters:
    bha:
      length_m: 20.0  # L: collar length between stabilisers (Table 1); a finite value in [1, 200] m
      collar_od_m: 0.1778  # D_co: collar outer diameter (Table 1); a finite value in (0, 1] m
      collar_id_m: 0.085  # D_ci: collar inner diameter (Table 1); a finite value in (0, 1] m
      density_kg_m3: 7860.0  # rho: steel density (Table 1); a finite value in (0, 25000] kg/m^3
      youngs_modulus_pa: 210000000000.0  # E: Young's modulus of steel (MODEL.md 3.1); a finite value in (0, 1e+12] Pa
      eccentricity_m: 0.00127  # e: mass-centre offset from the axis (Table 1); a finite value in [0, 0.05] m
      added_mass_coeff: 1.7  # C_A: fluid added-mass coefficient (Table 1); a finite value in [0, 10]
      drag_coeff: 1.0  # C_d: lateral fluid drag coefficient (Table 1); a finite value in [0, 10]
      inertia_kg_m2: 0.0  # J override; 0 = from the geometry: J_BHA (distributed) or J_pipe/3 + J_BHA (lumped) (MODEL.md 3.2); a finite value in [0, 1e+06] kg*m^2
      lateral_load: buoyed_modal  # gravity across the hole: buoyed_modal = (2/pi) q_b L sin(alpha), paper = m g sin(alpha) of Eq. 3 (MODEL.md 3.3); one of 'buoyed_modal', 'paper'
    pipe:
      length_m: 5000.0  # L_p: drill-pipe length = bit depth (MODEL.md 3.1); a finite value in [1, 20000] m
      od_m: 0.127  # d_co: drill-pipe outer diameter (Table 1); a finite value in (0, 1] m
      id_m: 0.085  # d_ci: drill-pipe inner diameter (Table 1); a finite value in (0, 1] m
      density_kg_m3: 7860.0  # drill-pipe steel density; a finite value in (0, 25000] kg/m^3
      shear_modulus_pa: 79300000000.0  # G: shear modulus of steel (MODEL.md 3.1); a finite value in (0, 1e+12] Pa
      tool_joint_od_m: 0.1651  # tool-joint outer diameter (6.5 in on 5-in pipe); a finite value in (0, 1] m
      joint_length_m: 9.14  # pipe joint length (range 2, 30 ft); a finite value in [0.5, 50] m
      friction_cased: 0.25  # pipe-casing (dynamic) friction factor above well.casing_shoe_md_m (MODEL.md 3.6); a finite value in [0, 2]
      friction_open_hole: 0.3  # pipe-open-hole (dynamic) friction factor below well.casing_shoe_md_m (Table 1 mu_p; MODEL.md 3.6); a finite value in [0, 2]
      static_friction_ratio: 1.1666666666666667  # static/dynamic ratio of the pipe friction torque (MODEL.md 3.6); a finite value in [1, 3]
      weakening_speed_m_s: 0.02  # velocity-weakening scale of the pipe-wall friction at the tool-joint surface (MODEL.md 3.6); a finite value in (0, 10] m/s
      torque_loss_n_m: -1.0  # T_z fixed value; -1 = computed by torque-drag along the well (MODEL.md 3.6); a finite value in [-1, 1e+06] N*m
      torque_drag_model: soft  # torque-drag model of the pipe's wall forces: soft | stiff (MODEL.md 4); one of 'soft', 'stiff'
    string:
      model: distributed  # distributed = N torsional elements carrying the pipe friction where the torque-drag puts it; lumped = the seed's 3-DOF model (MODEL.md 7); one of 'distributed', 'lumped'
      elements: 200  # N: torsional pipe elements (friction nodes) of the distributed string (MODEL.md 7.4); a finite value in [1, 500]
      scheme: characteristics  # how the distributed string's torsion is integrated: chain = RK4 on the lumped elements; characteristics = the torsional waves carried exactly between the friction nodes (method of characteristics at Courant number 1, MODEL.md 7.7); one of 'chain', 'characteristics'
      output_rate_hz: 10.0  # rate of string/joint_states; a finite value in (0, 1000] Hz
    well:
      name: build_hold_65  # well name (hardware_id of the diagnostics); a text value
      survey: build_hold_65  # survey CSV path, shipped well name, 'auto' (build-and-hold to the bit depth) or '' (none); a text value
      inclination_deg: 65.0  # alpha at the BHA; with a survey it must match the survey at bit depth; a finite value in [0, 90] deg
      hole_diameter_m: 0.2413  # D_z: bit/hole diameter (Table 1); a finite value in (0, 2] m
      mud_density_kg_m3: 1296.0  # rho_f: drilling-fluid density (Table 1); a finite value in [0, 3000] kg/m^3
      mud_viscosity_pa_s: 0.2  # mu_f1: drilling-fluid viscosity (Table 1); the newtonian rheology's; a finite value in [0, 10] Pa*s
      casing_shoe_md_m: 2500.0  # measured depth of the last casing shoe: cased hole above, open hole below (MODEL.md 3.6); a finite value in [0, 20000] m
    fluid:
      rheology: newtonian  # newtonian (well.mud_viscosity_pa_s) | bingham (PV, YP) | herschel_bulkley (K, n, yield stress); one of 'newtonian', 'bingham', 'herschel_bulkley'
      plastic_viscosity_pa_s: 0.025  # PV: Bingham plastic viscosity (accepts cP); a finite value in (0, 10] Pa*s
      yield_point_pa: 7.2  # YP: Bingham yield point, or the Herschel-Bulkley yield stress tau_y (accepts lbf/100ft2); a finite value in [0, 200] Pa
      hb_k_pa_sn: 0.3  # Herschel-Bulkley consistency K; a finite value in (0, 100] Pa*s^n
      hb_n: 0.7  # Herschel-Bulkley flow index n; a finite value in [0.1, 1.5]
    contact:
      stiffness_n_m: 4000000.0  # k_p: wall contact stiffness (Fig. 10); a finite value in (0, 1e+10] N/m
      damping_n_s_m: 18000.0  # c: wall contact damping, zeta~0.1 (MODEL.md 3.4); a finite value in [0, 1e+08] N*s/m
      mu_static: 0.35  # static BHA-wall friction (Table 1 'M'); a finite value in [0, 2]
      mu_dynamic: 0.3  # dynamic BHA-wall friction (Table 1 mu_0); a finite value in [0, 2]
      critical_velocity_m_s: 0.02  # v_st of Fig. 2(b) (Table 1): the BHA-wall ramp (regularised) or weakening speed (karnopp); a finite value in (0, 10] m/s
      friction_model: karnopp  # karnopp = true stick (stick band, MODEL.md 3.5) | regularised = the seed's ramp, which creeps; for the wall and every pipe element; one of 'karnopp', 'regularised'
      stick_band_m_s: 0.01  # karnopp: slip speed below which a contact holds (up to its static limit); a finite value in (0, 1] m/s
      stick_time_s: 0.005  # karnopp: time constant with which a held contact's slip speed relaxes to zero; a finite value in (0, 1] s
    bit:
      model: rgd  # seed = Eq. 14 with the WOB imposed | rgd = cutting + wear-flat contact of a PDC bit with the depth of cut (MODEL.md 9.3); one of 'seed', 'rgd'
      wob_n: 60000.0  # weight on bit (Table 1: 20 kN, below the rgd bit's wear-flat threshold of 36 kN); must stay below buckling; a finite value in [0, 1e+06] N
      b0_m: 0.014  # b0: bit-rock torque scale ('rock strength'); a finite value in [0, 1] m
      b1_s_rad: 1.51  # b1 (Table 1); a finite value in (0, 1000] s/rad
      b2_s_rad: 8.5  # b2 (Table 1); a finite value in [0, 1000] s/rad
      b3_s2_rad2: 5.47  # b3 (Table 1); a finite value in [0, 1000] s^2/rad^2
      rock_strength_pa: 100000000.0  # rgd: intrinsic specific energy epsilon of the rock (NORCE Detournay.cs; Richard et al. 2007: 10-300 MPa); a finite value in (0, 1e+10] Pa
      cutting_ratio: 0.8  # rgd: zeta, ratio of the axial to the tangential cutting force (NORCE; Detournay & Defourny 1992: 0.5-0.8); a finite value in (0, 5]
      contact_stress_pa: 60000000.0  # rgd: sigma, contact stress under the wear flats (NORCE); a finite value in [0, 1e+10] Pa
      wear_flat_length_m: 0.005  # rgd: l, total wear-flat length per blade (NORCE); a finite value in [0, 0.1] m
      blades: 5  # rgd: number of blades n of the PDC bit (NORCE); a finite value in [1, 20]
      bit_rock_friction: 0.9  # rgd: mu_b, friction under the wear flats (NORCE); a finite value in [0, 5]
      geometry_factor: 1.0  # rgd: gamma, the bit's friction geometry (1 for a flat face; NORCE); a finite value in [0, 5]
      surface_cells: 128  # rgd: cells of the rock-surface profile over one blade sector (the depth-of-cut history; MODEL.md 9.3); a finite value in [8, 4096]
    drive:
      mode: pi  # pi = the rig's speed-controlled drive (inertia, stiff digital PI, torque and torque-rate limits; MODEL.md 3.8) | speed = ideal kinematic drive (the seed's: perfect reflection at the top) | torque = torque setpoint; one of 'pi', 'speed', 'torque'
      controller: none  # stick-slip controller on the speed setpoint: none | softspeed (impedance-matched) | ztorque (torque feedback); docs/CONTROL.md; one of 'none', 'softspeed', 'ztorque'
      rotary_speed_rpm: 150.0  # rotary-speed setpoint (Table 1); a finite value in [0, 400] rpm
      torque_n_m: 0.0  # top-drive torque setpoint (torque mode); a finite value in [-200000, 200000] N*m
      inertia_kg_m2: 1500.0  # J_td: motors + gearbox + quill referred to the quill (torque/pi modes; MODEL.md 3.8); a finite value in (0, 100000] kg*m^2
      pi_kp_n_m_s_rad: 25500.0  # PI proportional gain (stiff: 50 Z, as Simulator4nDOF's stiff PI; K_p/J_td = 17 rad/s bandwidth, MODEL.md 3.8); a finite value in [0, 1e+07] N*m*s/rad
      pi_ki_n_m_rad: 7500.0  # PI integral gain (5 J_td, as Simulator4nDOF's stiff PI: zero at K_i/K_p = 0.29 rad/s, MODEL.md 3.8); a finite value in [0, 1e+07] N*m/rad
      torque_limit_n_m: 60000.0  # motor torque limit at the quill (pi mode); a finite value in (0, 1e+06] N*m
      torque_rate_limit_n_m_s: 100000.0  # motor torque slew limit (pi mode); 0 = none; a finite value in [0, 1e+08] N*m/s
      max_rotary_speed_rpm: 300.0  # largest accepted speed setpoint; a finite value in (0, 1000] rpm
      speed_slew_rpm_s: 0.0  # speed setpoint slew limit; 0 = none; a finite value in [0, 10000] rpm/s
      wob_slew_n_s: 0.0  # WOB setpoint slew limit; 0 = none; a finite value in [0, 1e+07] N/s
      command_timeout_s: 0.0  # stale-setpoint timeout; 0 = hold the last setpoint forever; a finite value in [0, 3600] s
    hoist:
      mode: autodriller  # wob = the WOB imposed at the bit, no axial string (the seed's) | autodriller = axial string, the twin's autodriller moves the block to hold cmd/wob | block_velocity = axial string, the block follows cmd/block_velocity (MODEL.md 9.2); one of 'wob', 'autodriller', 'block_velocity'
      lines: 10  # lines strung between crown and travelling block; a finite value in [2, 24]
      line_diameter_m: 0.0349  # drilling-line diameter (1-3/8 in); a finite value in [0.005, 0.1] m
      line_fill_factor: 0.4  # metallic area / d^2 of the line (6x19 IWRC: 0.40); a finite value in [0.1, 0.785]
      line_modulus_pa: 100000000000.0  # effective Young's modulus of the wire rope (6x19 IWRC: about 100 GPa); a finite value in [1e+09, 3e+11] Pa
      line_length_m: 30.0  # crown-to-block length of each line; a finite value in [1, 100] m
      max_block_speed_m_s: 1.0  # drawworks speed limit (both directions); a finite value in (0, 5] m/s
      max_block_accel_m_s2: 0.5  # drawworks acceleration limit; a finite value in (0, 20] m/s^2
      off_bottom_clearance_m: 0.3  # sim.initial_state = off_bottom: the bit's height above the hole bottom (picked up before spinning up); a finite value in [0, 100] m
      autodriller_kp_m_s_n: 1.0e-06  # autodriller WOB loop: block speed per N of WOB error (time constant 1/(kp k_string): 7 s on 5000 m of 5-in pipe); a finite value in [0, 0.01] m/(s*N)
      rop_window_s: 10.0  # rate of penetration = the hole drilled over this window / the window (a rig's ROP display averages likewise); a finite value in [0.1, 3600] s
      autodriller_ki_m_s2_n: 5.0e-08  # autodriller integral gain (the ROP it settles at; zero at ki/kp = 0.05 1/s); a finite value in [0, 0.01] m/(s^2*N)
      lengthen_every_m: 1.0  # the string lengthens by the hole drilled each time the hole is this much deeper than the string is long (pipe added at the top, MODEL.md 9.8; 0 = the string keeps pipe.length_m); a finite value in [0, 1000] m
    controller:
      impedance_n_m_s_rad: 0.0  # Z the controller matches; 0 = the pipe's J_p sqrt(G rho) (510 for 5-in pipe); a finite value in [0, 1e+06] N*m*s/rad
      period_s: 0.0  # stick-slip period the controller is tuned to; 0 = 2 pi/w_1 of the string with the top fixed (the node: estimated from the surface torque); a finite value in [0, 100] s
      inertia_kg_m2: 0.0  # softspeed: J_v of the virtual rotor; 0 = Z/w_s (quality factor 1: the widest match around w_s); a finite value in [0, 100000] kg*m^2
      filter_periods: 1.0  # ztorque: time constant of the torque's low-pass, in stick-slip periods; a finite value in [0.05, 100]
    sim:
      dt_s: 0.001  # fixed RK4 step; a finite value in [1e-06, 0.01] s
      duration_s: 60.0  # offline run length; a finite value in (0, 1e+06] s
      output_rate_hz: 100.0  # state output rate; a finite value in (0, 10000] Hz
      initial_state: off_bottom  # off_bottom (the rig's start) | rest (the seed's) | steady (MODEL.md 3.9); one of 'off_bottom', 'rest', 'steady'
      spinup_s: 10.0  # off_bottom: ramp of the rotary speed from 0 to the setpoint with WOB 0; a finite value in [0, 600] s
      off_bottom_s: 5.0  # off_bottom: rotation at the setpoint off bottom before the WOB is applied; a finite value in [0, 600] s
      wob_ramp_s: 10.0  # off_bottom: ramp of the WOB from 0 to the setpoint; a finite value in [0, 600] s
    vibration:
      window_s: 20.0  # sliding window of the estimators (NORCE SSIWindowSize); a finite value in (0, 3600] s
      n_blocks: 20  # sub-blocks of the window: resolution window_s/n_blocks; a finite value in [2, 1000]
      stick_speed_rad_s: 0.01  # bit stuck when its speed is below this: far under any creep, a held bit (karnopp) is at 0 (MODEL.md 5.3); the seed's regularised model used 0.5; a finite value in [0, 10] rad/s
      severity_threshold: 0.8  # stick-slip when (max-min)/(2 mean) reaches this (LAVI); a finite value in (0, 10]
      severity_cap: 10.0  # upper bound of the reported severity; a finite value in [1, 1000]
      stuck_fraction_threshold: 0.05  # stick-slip when the stuck time fraction reaches this; a finite value in (0, 1]
      min_surface_speed_rad_s: 1.0  # bit-speed statistics and severity only from samples with the surface at or above this (NORCE: 2*pi); a finite value in [0, 50] rad/s
      min_turning_speed_rad_s: 0.05  # the top drive turns from this speed: slower (stopped, a connection) nothing torsional is evaluated; a finite value in [0, 50] rad/s
      stall_fraction: 0.5  # the bit is also stuck when slower than this fraction of the surface speed (what decides below min_surface_speed_rad_s); a finite value in (0, 1]
      max_swing_fraction: 1.0  # never normal when the bit-speed swing max-min exceeds this fraction of the mean rotary speed (torsional_oscillation); a finite value in (0, 100]
      impact_rate_per_min: 10.0  # without the axial string (hoist.mode = wob: the WOB imposed, the seed's model) bouncing when low+high wall impacts reach this rate (the seed's lateral proxy, MODEL.md 5.2); a finite value in (0, 100000] 1/min
      bounce_fraction: 0.02  # with the axial string: bit bouncing when the bit is off bottom (WOB 0) for this fraction of the window's drilling time (MODEL.md 5.2); a finite value in (0, 1]
      impact_min_separation_s: 0.01  # a contact onset counts as an impact only after this long out of contact (chatter filter); a finite value in [0, 10] s
      whirl_dead_band_rad_s: 0.1  # whirl 'none' when |mean whirl rate| is at most this; a finite value in [0, 100] rad/s
      whirl_dead_band_fraction: 0.1  # ... or at most this fraction of |mean BHA speed|; a finite value in [0, 10]
      whirl_min_radius_m: 0.0001  # whirl not evaluated below this RMS orbit radius; a finite value in [0, 1] m
      change_fraction: 0.1  # a setpoint change restarts settling only when it moves a setpoint by more than this fraction of its value at the last marked change (any move from 0): a controller's small modulation is no new operating point (0: every change); a finite value in [0, 10]
    follow:
      members: 24  # ensemble members (batch-engine strings stepped together); a finite value in [4, 512]
      model_elements: 50  # pipe elements of each member's distributed string (fewer than the twin's 100 for cost; 25 already sticks where 100 does not: docs/FOLLOW.md); a finite value in [1, 500]
      seed: 1  # random seed of the ensemble's initial spread; a finite value in [0, 2.14748e+09]
      friction_prior_std: 0.1  # prior standard deviation of each friction factor (the prior mean is pipe.friction_open_hole of the model); a finite value in (0, 1]
      friction_min: 0.02  # lowest friction factor a member may take; a finite value in [0, 1]
      friction_max: 0.6  # highest friction factor a member may take (capped at start to what the members' RK4 step keeps stable); a finite value in [0.01, 2]
      friction_walk_per_sqrt_s: 0.003  # random walk of the friction factors (lets them follow a slow change; keeps the ensemble alive); a finite value in [0, 0.1] 1/s^0.5
      friction_window_s: 10.0  # the published friction factors are the ensemble's posterior means over this much data time, their band widened by the means' spread (longer than a stick-slip cycle: in stick-slip the update swings with the cycle; 0 = the latest; docs/FOLLOW.md 1); a finite value in [0, 600] s
      friction_systematic_std: 0.008  # systematic error added in quadrature to the friction band (unknown mud, rock and BHA; docs/FOLLOW.md); a finite value in [0, 0.2]
      speed_noise_rpm: 0.5  # rotary-speed sensor noise: the members are driven by the measured speed, so it is added to the bit-speed band; a finite value in [0, 100] rpm
      torque_noise_fraction: 0.01  # surface-torque sensor noise, fraction of the reading; a finite value in [0, 1]
      torque_noise_floor_n_m: 100.0  # surface-torque noise floor; a finite value in [1, 100000] N*m
      model_error_fraction: 0.02  # model error of the predicted surface torque, fraction of the reading (added to the sensor noise); a finite value in [0, 1]
      state_gain: 0.0  # fraction of the Kalman increment applied to the members' pipe and bit speeds (0: by selection only; 1: the full EAKF update, which tracks stick-slip better but diverged in one case of ten; docs/FOLLOW.md 1); a finite value in [0, 1]
      resample_s: 3.0  # every this long (data time) the worst-fitting members are replaced by copies of the best (0 = never; docs/FOLLOW.md); a finite value in [0, 600] s
      resample_fraction: 0.25  # fraction of the members replaced at each resampling; a finite value in [0, 0.5]
      smoother_lag_s: 2.0  # the bit speed is estimated this long in the past, with the torque measured since (the surface sees the bit one wave travel, 1.6 s on 5000 m, later; 0 = a filter estimate of now); a finite value in [0, 10] s
      bit_speed_method: waves  # waves = the surface's speed and torque carried down the string's characteristics to the bit (needs follow.smoother_lag_s >= the wave travel time; the ensemble where data are missing) | ensemble = the members' mean (docs/FOLLOW.md 1); one of 'waves', 'ensemble'
      bit_speed_window_s: 1.0  # window of the edge-preserving mean over each of the surface's waves in the bit speed (removes the sensors' white noise, keeps the slip's fronts; the up wave's within what follow.smoother_lag_s leaves after the wave travel; 0 = none; docs/FOLLOW.md 1); a finite value in [0, 10] s
      trip_max_rotary_speed_rad_s: 0.1  # below this rotary speed, with the bit depth moving, the string trips and the hook load observes the friction (docs/FOLLOW.md 1); a finite value in [0, 10] rad/s
      trip_min_speed_m_s: 0.05  # the bit depth's rate that makes a trip (picking up: shallower; slacking off: deeper); a finite value in [0.001, 10] m/s
      trip_rate_window_s: 1.0  # the bit depth's rate is taken over this long; a finite value in [0.05, 60] s
      trip_min_s: 5.0  # a trip's phase (picking up or slacking off) gives its mean hook load once it lasted this long; a finite value in [0.1, 600] s
      trip_pair_max_s: 600.0  # a pick-up and a slack-off make a pair only if the earlier ended at most this long before the later (the string's length and the hole change between trips); a finite value in [1, 86400] s
      hook_noise_fraction: 0.01  # hook-load sensor noise, fraction of the reading; a finite value in [0, 1]
      hook_model_error_fraction: 0.02  # the soft string's model error of a pick-up minus slack-off hook load, fraction of it (1.2 % against the axial twin, MODEL.md 9.7; docs/FOLLOW.md 1); a finite value in [0, 1]
      output_rate_hz: 10.0  # rate of the estimates (the ensemble is stepped in slots of this period, whatever the data rate); a finite value in [1, 100] Hz
      reorder_window_s: 0.5  # samples are held this long (stamp time) to put out-of-order ones back in order; older arrivals are late and dropped; a finite value in [0, 10] s
      gap_s: 2.5  # a surface-torque gap longer than this is reported (the ensemble predicts through it, its band widening); a finite value in [0.05, 600] s
      stale_s: 5.0  # inputs silent this long (wall time) are stale: the estimates stop and /diagnostics says so; a finite value in [0.1, 3600] s
      bit_depth_tolerance_m: 30.0  # a measured bit depth this far from the model's pipe.length_m is reported; a finite value in [0, 10000] m
