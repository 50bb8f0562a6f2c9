"""Design optimisation: the [optimize] statement as an NLP for Ipopt, verified by analysis."""
