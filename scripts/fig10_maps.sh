#!/usr/bin/env bash
# Regenerate the Fig. 10 maps of docs/RESULTS.md with the CLI (65 deg, k_p 4e6; mu_p 0.35, WOB 35 kN unless swept).
# Usage: bash scripts/fig10_maps.sh [rest|steady|off_bottom] [distributed|lumped]
# The lumped (seed's) maps keep their historic names fig10X_<start>; the distributed ones are fig10X_distributed_<start>.
set -euo pipefail
init=${1:-rest}
model=${2:-distributed}
dt=${DRILL_TWIN:-.venv/bin/drill-twin}
# 60-s cells, the classifier on the last 40 s (two windows, so that a verdict can be called settled); the off_bottom
# start drills from 25 s on (its estimators restart then), so its cells run 70 s.
duration=60; [ "$init" = off_bottom ] && duration=70
common=(--set well.survey=auto --set well.inclination_deg=65 --set contact.stiffness_n_m=4e6
        --set pipe.friction_open_hole=0.35 --set bit.wob_n=35000 --set sim.initial_state="$init"
        --set hoist.mode=wob --set bit.model=seed
        --duration "$duration" --settle 20 --no-progress --force)
if [ "$model" = lumped ]; then
  common+=(--set string.model=lumped --set bha.lateral_load=paper --set contact.friction_model=regularised
           --set well.casing_shoe_md_m=0 --set vibration.stick_speed_rad_s=0.5); name=$init  # params.SEED_MODEL
else
  # the maps of docs/RESULTS.md were made with the ideal speed drive (the default until the rig's PI drive)
  common+=(--set string.model=distributed --set drive.mode=speed); name=distributed_$init
fi
mkdir -p docs/maps docs/figures
run() { local tag=$1; shift; echo "== fig10$tag ($model, $init)"; "$dt" sweep "${common[@]}" "$@" \
          --out "docs/maps/fig10${tag}_${name}.csv" --plot "docs/figures/fig10${tag}_${name}.png"; }
# (a) from the shipped casing shoe (2500 m) down: a bit above the shoe is refused (well.casing_shoe_md_m <= pipe.length_m)
run a --x rotary_speed_rpm=20:200:10 --y pipe.length_m=2500:6000:500
run b --x rotary_speed_rpm=20:200:10 --y pipe.friction_open_hole=0.15:0.5:0.05
run c --x rotary_speed_rpm=20:200:10 --y bit.b0_m=0.005:0.04:0.005
run d --x rotary_speed_rpm=20:200:10 --y bit.wob_n=10000:160000:10000
