"""Driving a camera through a plan: routes and scripted drives, routes across the floors of a
building (lifts, stairs), and the map with a route drawn on it."""
