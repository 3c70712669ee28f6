"""vlv: Value Learning from Videos."""

from vlv import schema

schema.register()  # the config groups' typed schemas (conf/*/*.yaml start from them)
