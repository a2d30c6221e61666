"""The gate as a service: the evolver's side of validation, operator decisions, tickets,
outcomes, the study plays' table and the stored transfer predictor applied. The pure
rules it applies are in ``models.gate``; the study that fills that table and the fitting
of the predictor are research, in :mod:`lab`."""
