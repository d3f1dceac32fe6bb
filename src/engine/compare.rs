//! Cross-validation of the engine against the ODE backend (placeholder).
