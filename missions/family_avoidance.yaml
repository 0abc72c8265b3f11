# Paper Table III, "Avoidance": F(l^a_5 & F l^b_5) & G !l^c_0.
name: "avoidance: {a}, {b}, never {c}"
description: Visit the {a}, then the {b}, and never come near the {c}.
placeholders: [a, b, c]
formula: F(a & F b) & G !c
atoms:
  a: {object: "{a}", dwell_s: 5}
  b: {object: "{b}", dwell_s: 5}
  c: {object: "{c}", dwell_s: 0}
