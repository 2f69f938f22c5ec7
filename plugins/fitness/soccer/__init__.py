"""The soccer world's fitness terms (paper eq. 2): f_WG ``approach``, f_BC ``control``, f_BK ``kick``."""
