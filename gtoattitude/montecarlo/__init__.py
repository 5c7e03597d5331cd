"""The Monte Carlo dispersion engine: dispersions, sampling, chunked runs over the ensemble (docs/montecarlo.md)."""
