"""Flight controllers: pure PID (A), pure MPC (B), cascade PID-MPC (C), parallel PID-MPC (D)."""
