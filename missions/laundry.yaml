# The worked example of paper §III. ProcTHOR houses have no washing machine: in those,
# the mission cannot be completed and ends infeasible.
name: laundry
description: Take the sheets from the washing machine and change the bed
  without bothering the people on the sofa.
formula: F(wash & F bed) & G !sofa
atoms:
  wash: {object: washing machine, dwell_s: 10}
  bed:  {object: bed, dwell_s: 90}
  sofa: {object: sofa}            # dwell_s 0: under negation it holds on entry
