"""Policies that imitate a driver from demonstrations on the eq. (11) input representation.

* :mod:`agents.imitation.demonstrations`: recorded episodes as training sets, the driver's reaction
  delay and steering deadband read off them;
* :mod:`agents.imitation.policy`: :class:`~agents.imitation.policy.RepresentationPolicy`, the shared
  SB3-style driving of any model of the representation's input vector (histories, decisions every
  tau steps, the delay);
* :mod:`agents.imitation.hcs`: the HCS agent, a cascade network trained by NDEKF;
* :mod:`agents.imitation.pedal`: the HCS agent's pedal output for a driver who works the pedal in
  bands (levels read off the data, a mode classifier with hysteresis, pulses);
* :mod:`agents.imitation.bc`: behaviour cloning, an MLP on the same inputs and targets;
* :mod:`agents.imitation.dagger`: DAgger, the interactive drift remedy.
"""
