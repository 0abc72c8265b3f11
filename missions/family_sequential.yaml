# Paper Table III, "Sequential": F(l^a_5 & F(l^b_5 & F l^c_5)).
name: "sequential: {a}, {b}, {c}"
description: Visit the {a}, then the {b}, then the {c}.
placeholders: [a, b, c]
formula: F(a & F(b & F c))
atoms:
  a: {object: "{a}", dwell_s: 5}
  b: {object: "{b}", dwell_s: 5}
  c: {object: "{c}", dwell_s: 5}
