"""What we measure: touchdowns, folds and their geometry, steady state."""
