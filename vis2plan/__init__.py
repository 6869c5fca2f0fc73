"""The ``vis2plan`` command line, run-directory handling and the HTML report."""
