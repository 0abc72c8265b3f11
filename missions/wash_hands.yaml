name: wash hands before cooking
description: Wash your hands at a sink before you open the fridge, then open it.
formula: (!fridge U sink) & F fridge
atoms:
  sink: {object: sink, dwell_s: 10}
  fridge: {object: fridge, dwell_s: 5}
