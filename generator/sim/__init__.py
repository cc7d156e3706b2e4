"""Stage 5: closed-loop simulation over the emitted code: backends, metrics, figures, sweeps."""
