"""Stage 7, tools: benchmarks and plots, on top of every stage below."""
