"""Benchmarks of the simulated rig behind ``dexmove bench sim`` and ``dexmove bench perception`` (numbers,
never assertions). They build simulated rigs, so they live in the application shell."""
