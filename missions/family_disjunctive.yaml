# Paper Table III, "Disjunctive":
#   (F(l^a_5 & F l^b_5) & G !l^c_0) | (F(l^c_5 & F l^d_5) & G !l^a_0).
# l^a_5 and l^a_0 are different propositions on the same object (stay 5 s / come within
# range), so each object used both ways has two atoms.
name: "disjunctive: {a} then {b} avoiding {c}, or {c} then {d} avoiding {a}"
description: Either visit the {a} and then the {b} without coming near the {c}, or visit
  the {c} and then the {d} without coming near the {a}.
placeholders: [a, b, c, d]
formula: (F(a & F b) & G !near_c) | (F(c & F d) & G !near_a)
atoms:
  a: {object: "{a}", dwell_s: 5}
  b: {object: "{b}", dwell_s: 5}
  c: {object: "{c}", dwell_s: 5}
  d: {object: "{d}", dwell_s: 5}
  near_a: {object: "{a}", dwell_s: 0}
  near_c: {object: "{c}", dwell_s: 0}
