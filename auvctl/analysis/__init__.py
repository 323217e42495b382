"""What a run means: metrics, threshold and baseline checks, sweep statistics, figures, rendering of tables."""
