"""The cross-checks against MuJoCo: statics (``statics``) and modes (``modes``)."""
