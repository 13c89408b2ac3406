"""From optima to surfaces: the fits, the model selection, the gates, the JSON export, the stage."""
