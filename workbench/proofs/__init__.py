"""One module per claim about the paper's stability argument (see ``workbench prove``)."""
