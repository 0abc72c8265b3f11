# The default mission of `coexplore up`.
name: find fridge
description: Find the fridge and stay next to it for five seconds.
formula: F fridge
atoms:
  fridge: {object: fridge, dwell_s: 5}
