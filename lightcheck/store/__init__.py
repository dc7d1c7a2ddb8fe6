"""The record and where it is kept (floor 2, above ``figures``): the result model (``result``),
every file lightcheck writes (``storage``) and the goldens (``goldens``)."""
