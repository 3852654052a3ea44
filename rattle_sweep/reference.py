"""The paper's reference conditions, written once (MODEL.md §9, §11).

No imports: the CLI's help text reads them without loading the model.
"""

#: The paper's two measured lubricant points: its 39.4 °C and 24.2 °C comparisons.
PAPER_TEMPERATURES_C = (39.4, 24.2)
PAPER_VISCOSITIES_PA_S = (0.0512, 0.0951)

#: A wheel rattles when its RR (or SR) exceeds this: the paper's criterion (MODEL.md §8).
RATTLE_RR = 1.0

#: A case's oil temperature when none is given: the paper's pair and 39.4 °C transaxle.
DEFAULT_TEMPERATURE_C = PAPER_TEMPERATURES_C[0]
