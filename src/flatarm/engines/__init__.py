"""Independent engines driven by flatarm's plans (MuJoCo), each compared with flatarm's own motion."""
