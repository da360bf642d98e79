"""Entry points that use msenv's public API: demos, training, evaluation, heuristics."""
