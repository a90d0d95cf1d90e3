"""What a trained run gives: evaluation, reports, plots and exported policies."""
