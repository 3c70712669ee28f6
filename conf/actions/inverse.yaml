# The paper's action labels: the inverse model psi (conf/inverse/), trained on interaction in E_train,
# labels every transition of the videos with one of the 3 moves. The same as leaving `actions` out.
defaults:
  - /schema/actions/inverse@_here_   # typed keys (vlv.schema): a misspelt key fails at compose
  - _self_
source: inverse
