"""Cascade neural networks with variable activation functions, trained by NDEKF or quickprop.

The article's "Cascade Neural Network Architecture", "Variable Activation Functions" and
"Node-Decoupled Extended Kalman Filtering" (eq. 1-10, Tables 1-2). Start with
:class:`CascadeRegressor`::

    from agents.cascade import CascadeRegressor
    model = CascadeRegressor(max_hidden_units=10, random_state=0).fit(X, y)
    model.predict(X_new)
    model.save("model.npz"); CascadeRegressor.load("model.npz")
"""

from agents.cascade.errors import KalmanDivergenceError
from agents.cascade.ndekf import NDEKFTrainer
from agents.cascade.network import CascadeNetwork, n_weights
from agents.cascade.quickprop import QuickpropTrainer
from agents.cascade.regressor import FORMAT_VERSION, CascadeRegressor
from hcs_gym.checks import NotFittedError
from hcs_gym.files import ModelFileError

__all__ = [
    "FORMAT_VERSION",
    "CascadeNetwork",
    "CascadeRegressor",
    "KalmanDivergenceError",
    "ModelFileError",
    "NDEKFTrainer",
    "NotFittedError",
    "QuickpropTrainer",
    "n_weights",
]
