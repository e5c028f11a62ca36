"""Message transports: the in-process simulated bus (and its clock)."""

from marsmarket.bus.sim import Bus, BusObserver, Envelope, Faults, SimBus, Simulation

__all__ = ["Bus", "BusObserver", "Envelope", "Faults", "SimBus", "Simulation"]
