"""Figures (floor 2, the lowest folder): how an image pair is measured and drawn (``metrics``,
``ztest``), the colour maps and PNG encoding (``colormaps``) and the timings (``timing``)."""
