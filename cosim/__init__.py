"""Co-simulation master: components, connections with delays, stepping, observers, scenarios."""
