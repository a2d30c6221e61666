"""The gate as a service: the evolver's side of validation, operator decisions, tickets,
outcomes and the reality study. The pure rules it applies are in ``models.gate``."""
