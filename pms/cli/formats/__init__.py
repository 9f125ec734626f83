"""The outputs of the commands whose results are not ``pms solve``'s (that one is
``pms_analytic.model.output``): one module per result, its text, JSON and CSV forms and its
figure."""
