"""The benchmarks (`make bench`): each prints its table and writes it to out/bench/NAME.md."""
