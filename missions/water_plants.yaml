name: water the plants
description: Fill the watering can at a sink or the bathtub, then water a house plant.
formula: F((sink | bathtub) & F house_plant)
atoms:
  sink: {object: sink, dwell_s: 5}
  bathtub: {object: bathtub, dwell_s: 5}
  house_plant: {object: house plant, dwell_s: 5}
