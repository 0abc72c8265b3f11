name: breakfast
description: Take the milk from the fridge, warm it in the microwave, then bring it to
  the dining table.
formula: F(fridge & F(microwave & F dining_table))
atoms:
  fridge: {object: fridge, dwell_s: 5}
  microwave: {object: microwave, dwell_s: 10}
  dining_table: {object: dining table, dwell_s: 5}
