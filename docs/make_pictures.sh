#!/usr/bin/env bash
# Makes the pictures of docs/results.md's "Pictures" section and the README's: a
# `--preview` of each of the paper's nine models solved at level 2
# (docs/pictures/<model>.png, 480x360), the convergence plot of one run and the table
# plot of max |H| against level (docs/pictures/*.svg), and the three topologies of the
# README's "Solving your own boundary".
# Run from anywhere: bash docs/make_pictures.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p soapfilm
bin=${CARGO_TARGET_DIR:-target}/release/soapfilm
out=docs/pictures
mkdir -p "$out"
for model in freeform-kinks freeform-annulus freeform-saddle helicoid catenoid enneper \
    pavilion umbrella palace; do
    "$bin" example "$model" --level 2 --quiet --preview "$out/$model.png" --preview-size 480x360
    echo "$out/$model.png"
done
# The README's three topologies: one loop (a lattice disk), two loops of unequal counts,
# an outer loop around two holes.
for boundary in polygon-5 rings-48-32 roof-two-skylights; do
    "$bin" solve "data/$boundary.obj" --level 2 --quiet --preview "$out/$boundary.png" \
        --preview-size 320x240
    echo "$out/$boundary.png"
done
"$bin" example pavilion --level 1 --quiet --plot "$out/pavilion-convergence.svg"
echo "$out/pavilion-convergence.svg"
"$bin" table --max-level 2 --plot "$out/table.svg" 2>/dev/null
echo "$out/table.svg"
