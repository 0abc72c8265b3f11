name: movie night
description: Fetch the laptop, switch on the television, then settle on the sofa; the
  children are asleep, so keep away from the beds the whole time.
formula: F(laptop & F(television & F sofa)) & G !bed
atoms:
  laptop: {object: laptop, dwell_s: 5}
  television: {object: television, dwell_s: 5}
  sofa: {object: sofa, dwell_s: 5}
  bed: {object: bed}
