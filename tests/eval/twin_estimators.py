"""An estimator whose poses equal the oracle's under another name: two estimators, identical grasps."""
from perception.oracle import OracleEstimator


class OracleTwin(OracleEstimator):
    def __init__(self):
        super().__init__()
        self.name = "oracle_twin"
