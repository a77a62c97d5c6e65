"""The work of each stage of ``compare study``, one module per stage, so that a stage's cache
key hashes the code that computes it and no other stage's (compare.cache.STAGE_CODE)."""
