"""LTLf missions (paper §III, §IV-B, §IV-D): parser (:mod:`.parser`), syntax
(:mod:`.syntax`), finite-trace semantics (:mod:`.semantics`), the DFA as data
(:mod:`.dfa`), the compiler (:mod:`.compiler`), the planner's analysis (:mod:`.analysis`)
and mission files (:mod:`.mission_file`)."""
