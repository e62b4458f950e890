"""Python client of the MMST trajectory-prediction service (mmst.v1.TrajectoryPredictor).

    from mmst_client import Client, VectorPatch, Polyline
    with Client("localhost:50051") as c:
        p = c.predict(track, VectorPatch({"drivable_area": [Polyline([(0, 0), (100, 0)], 7)]}), k=10)
        p.world  # [10, 12, 2] numpy, world frame

`messages` is the generated protobuf module (mmst.v1 PredictRequest, MapPatch, ...).
"""
from ._proto.mmst.v1 import predictor_pb2 as messages
from .client import Client, Prediction, PredictionError, Tls
from .inputs import Polygon, Polyline, RasterPatch, VectorPatch, history_from_array

__all__ = ["Client", "Prediction", "PredictionError", "Tls", "RasterPatch", "VectorPatch", "Polygon", "Polyline",
           "history_from_array", "messages"]
