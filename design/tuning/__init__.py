"""Per-point tuning: the NLP, its solve policy, the sweep over the grid with its cache and JIT."""
