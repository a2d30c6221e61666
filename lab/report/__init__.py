"""``dualsim-lab report``: a run's figures, gate tables and candidate sheets from its store."""
