"""The soccer world's behaviors: B1, B2 (``approach``), B3, B4 (``control``), B5–B7 (``kicks``)."""
