# @package controller
# The settings of each registered control law that has its own sub-section of `controller`
# (msev_cli/controllers/registry.py). A law's keys live here once; the presets of the
# `controller` group (aerosonde, paper) may override them. The MSEV weights (W, S, U, ...) are
# the presets' own keys. docs/extending.md shows a new law added here.
{}
