"""CadQuery test artefacts: the stepped board, circle-grid targets, their CAD truth and export.

Only this package imports CadQuery, and only inside the functions that build solids; the truth
it hands on is plain numpy/pandas.
"""

from .board import BoardSpec, BoardSpecError, BoardTruth, board_truth

__all__ = ["BoardSpec", "BoardSpecError", "BoardTruth", "board_truth"]
