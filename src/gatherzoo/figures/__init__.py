"""Figures, one module per subject: maps, plan (Fig. 3, 4, 7)."""
