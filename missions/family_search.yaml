# Paper Table III, "Object search": F l^a_5.
name: "object search: {a}"
description: Find the {a} and stay next to it.
placeholders: [a]
formula: F a
atoms:
  a: {object: "{a}", dwell_s: 5}
