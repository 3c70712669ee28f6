"""vlv: Value Learning from Videos."""
