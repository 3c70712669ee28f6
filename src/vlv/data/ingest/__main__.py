"""`python -m vlv.data.ingest`: see `vlv.data.ingest.cli`."""

from vlv.data.ingest.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
