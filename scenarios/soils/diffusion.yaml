# The independent soil (sim/soil.py): production and diffusion in a soil column under the chamber,
# seal leakage, warming and humidity, ebullition, tubing lag, AR(1) analyzer noise.
gas:
  soil: diffusion
  fluxes: {plot-1: 150, plot-2: 3}
