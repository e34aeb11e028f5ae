"""Colours (RGB) of the driver's view, its HUD and map."""

from __future__ import annotations

Colour = tuple[int, int, int]

SKY_TOP_COLOUR: Colour = (62, 118, 196)
SKY_HORIZON_COLOUR: Colour = (186, 212, 236)
HILL_COLOUR: Colour = (112, 138, 150)
GROUND_NEAR_COLOUR: Colour = (58, 112, 46)
GROUND_FAR_COLOUR: Colour = (132, 158, 120)
ROAD_COLOUR: Colour = (78, 78, 84)
EDGE_COLOUR: Colour = (244, 244, 244)
MEDIAN_COLOUR: Colour = (250, 198, 36)
FINISH_COLOUR: Colour = (214, 38, 38)
HUD_TEXT_COLOUR: Colour = (240, 240, 240)
HUD_PANEL_COLOUR: Colour = (22, 24, 30)
HUD_TRACK_COLOUR: Colour = (70, 72, 80)
MAP_ROAD_COLOUR: Colour = (200, 200, 206)
GAS_COLOUR: Colour = (70, 200, 90)
BRAKE_COLOUR: Colour = (225, 60, 50)
CAR_MARKER_COLOUR: Colour = (255, 214, 0)
PULSE_COLOUR: Colour = (255, 140, 0)
"""The perturbation marker: an active pulse in the applied command."""
WARNING_TEXT_COLOUR: Colour = (255, 200, 60)
WARNING_PANEL_COLOUR: Colour = (110, 20, 20)
ADVICE_COLOUR: Colour = (80, 220, 255)
"""A teacher's advice: ghost markers on the read-outs, its path in the view and the map, the p(t) plot."""
