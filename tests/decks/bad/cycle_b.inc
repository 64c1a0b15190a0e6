seed 1
include include_cycle.deck
