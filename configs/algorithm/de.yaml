# DE [45], DE/rand/1/bin (Storn & Price 1997) with the Yarpiz YPEA107 defaults (algorithms/de.py).
name: de
encoding: cartesian
params:
  population_size: 500        # N (§4.1)
  scale_min: 0.2              # beta ~ U(scale_min, scale_max)^D per mutant (YPEA107)
  scale_max: 0.8
  crossover_rate: 0.2         # pCR (YPEA107; Storn-Price / PlatEMO use 0.9)
  selection: strict           # "<" (YPEA107); non_strict "<=" (Storn's code)
  replacement: in_place       # YPEA107 replaces inside the generation (exact); or generational
  batching: exact             # independent targets asked together, none discarded; speculative
