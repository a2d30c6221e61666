"""The repertoire: kicks kept for being different, not only for being the best."""
