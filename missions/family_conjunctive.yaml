# Paper Table III, "Conjunctive": F(l^a_5 & F l^b_5) & F(l^c_5 & F l^d_5).
name: "conjunctive: {a} then {b}, and {c} then {d}"
description: Visit the {a} and later the {b}; also visit the {c} and later the {d}.
placeholders: [a, b, c, d]
formula: F(a & F b) & F(c & F d)
atoms:
  a: {object: "{a}", dwell_s: 5}
  b: {object: "{b}", dwell_s: 5}
  c: {object: "{c}", dwell_s: 5}
  d: {object: "{d}", dwell_s: 5}
