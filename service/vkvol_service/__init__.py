"""The vkvol HTTP render-job service (FastAPI + Dramatiq). Only the package exists so far."""
