name: bedtime
description: Brush your teeth at a sink and use the toilet, in any order, before going
  to bed.
formula: (!bed U sink) & (!bed U toilet) & F bed
atoms:
  sink: {object: sink, dwell_s: 5}
  toilet: {object: toilet, dwell_s: 5}
  bed: {object: bed, dwell_s: 5}
