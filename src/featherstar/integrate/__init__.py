"""Time integration shared by the compiled models (fixed-step RK4, event-segmented)."""
