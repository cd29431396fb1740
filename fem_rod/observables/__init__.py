"""Observables of docs/theory/rod.md#theory-observables and the energy budget of docs/theory/rod.md#theory-energy-budget."""
from fem_rod.observables.energy import EnergyBudget, energy_budget
from fem_rod.observables.gait import GaitMetrics, Kymographs, kymographs, measure_gait

__all__ = ["measure_gait", "GaitMetrics", "kymographs", "Kymographs", "energy_budget", "EnergyBudget"]
