"""DexMove tasks: language goal parsing and compositions of skills (sorting, handover, tidying)."""
