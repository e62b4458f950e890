"""Client of mmst.v1.TrajectoryPredictor: a deadline per attempt, retries on UNAVAILABLE with
exponential backoff, TLS, and answers as numpy arrays. Mirrors the C++ client (client/client.h).
"""
import time
from concurrent.futures import Future
from dataclasses import dataclass
from typing import List, Optional, Sequence

import grpc
import numpy as np

from ._proto.mmst.v1 import predictor_pb2 as pb
from ._proto.mmst.v1 import predictor_pb2_grpc as pb_grpc
from .inputs import MapLike, history_from_array, histories_to_proto, map_to_proto


class PredictionError(Exception):
    """A call the service refused or could not answer: the gRPC status code and its details."""

    def __init__(self, code: grpc.StatusCode, details: str, method: str = ""):
        super().__init__(f"{method + ': ' if method else ''}{code.name}: {details}")
        self.code = code
        self.details = details
        self.method = method


@dataclass
class Tls:
    """TLS settings: the PEM CA to trust; for mutual TLS also a client certificate and key."""
    ca_pem: bytes
    cert_pem: Optional[bytes] = None
    key_pem: Optional[bytes] = None
    server_name: Optional[str] = None  # overrides the name checked in the server certificate

    @staticmethod
    def from_files(ca: str, cert: Optional[str] = None, key: Optional[str] = None,
                   server_name: Optional[str] = None) -> "Tls":
        def read(path):
            if path is None:
                return None
            with open(path, "rb") as f:
                return f.read()
        return Tls(read(ca), read(cert), read(key), server_name)


@dataclass
class Prediction:
    """One agent's answer. Arrays: k trajectories of F future points."""
    agent_id: str
    agent_pose: np.ndarray     # [3]: x, y, heading at t (defines the agent frame)
    world: np.ndarray          # [k, F, 2] world frame
    agent: np.ndarray          # [k, F, 2] agent frame at t (+x along the heading, +y to its left)
    times: np.ndarray          # [F] seconds, t + (i + 1) * step
    probabilities: np.ndarray  # [k]; samples: 1 / k; modes: cluster mass, most likely first
    model_name: str = ""
    model_version: str = ""

    @property
    def k(self) -> int:
        return int(self.world.shape[0])

    @staticmethod
    def from_proto(p: "pb.AgentPrediction", model_name: str = "", model_version: str = "") -> "Prediction":
        k = len(p.trajectories)
        f = len(p.trajectories[0].world) if k else 0
        world = np.empty((k, f, 2))
        agent = np.empty((k, f, 2))
        times = np.array([pt.time_s for pt in p.trajectories[0].world]) if k else np.empty(0)
        for i, t in enumerate(p.trajectories):
            world[i] = [(pt.x, pt.y) for pt in t.world]
            agent[i] = [(pt.x, pt.y) for pt in t.agent]
        return Prediction(agent_id=p.agent_id,
                          agent_pose=np.array([p.agent_pose.x, p.agent_pose.y, p.agent_pose.heading]),
                          world=world, agent=agent, times=times,
                          probabilities=np.array([t.probability for t in p.trajectories]),
                          model_name=model_name, model_version=model_version)


# grpc.health.v1 without its generated stubs (Debian ships no grpcio-health-checking): the two
# messages are one field each.
def _encode_health_request(service: str) -> bytes:
    data = service.encode("utf-8")
    out = bytearray(b"\x0a")
    n = len(data)
    while True:
        byte = n & 0x7F
        n >>= 7
        out.append(byte | (0x80 if n else 0))
        if not n:
            break
    return bytes(out) + data if data else b""


def _decode_health_response(data: bytes) -> int:
    if len(data) >= 2 and data[0] == 0x08:
        return data[1]
    return 0  # field absent: UNKNOWN


_HEALTH_NAMES = {0: "UNKNOWN", 1: "SERVING", 2: "NOT_SERVING", 3: "SERVICE_UNKNOWN"}


class Client:
    """client = Client("localhost:50051"); p = client.predict(track, patch, k=10)

    `target` is "host:port", or several comma-separated ("a:1,b:2"), balanced round robin (as the
    C++ client does). `deadline_s` bounds each attempt; UNAVAILABLE is retried up to `max_attempts`
    times with exponential backoff. `model_name` / `model_version` choose the served model that
    answers every call ("": the server's default model, its newest version; list_models() says
    what is served).
    """

    def __init__(self, target: str, deadline_s: float = 2.0, tls: Optional[Tls] = None, max_attempts: int = 3,
                 initial_backoff_s: float = 0.05, backoff_multiplier: float = 2.0, model_name: str = "",
                 model_version: str = ""):
        if deadline_s <= 0:
            raise ValueError("deadline_s must be > 0")
        self.model_name = model_name
        self.model_version = model_version
        self.deadline_s = deadline_s
        self.max_attempts = max(1, int(max_attempts))
        self.initial_backoff_s = initial_backoff_s
        self.backoff_multiplier = backoff_multiplier
        options = [("grpc.lb_policy_name", "round_robin"), ("grpc.max_receive_message_length", 256 * 1024 * 1024)]
        uri = target
        if "," in target:
            uri = "ipv4:" + target
        elif "://" not in target and ":" in target and not target[0].isdigit():
            uri = "dns:///" + target
        if tls is not None:
            if tls.server_name:
                options.append(("grpc.ssl_target_name_override", tls.server_name))
            credentials = grpc.ssl_channel_credentials(tls.ca_pem, tls.key_pem, tls.cert_pem)
            self._channel = grpc.secure_channel(uri, credentials, options=options)
        else:
            self._channel = grpc.insecure_channel(uri, options=options)
        self._stub = pb_grpc.TrajectoryPredictorStub(self._channel)
        self._health = self._channel.unary_unary("/grpc.health.v1.Health/Check",
                                                 request_serializer=_encode_health_request,
                                                 response_deserializer=_decode_health_response)

    def close(self):
        self._channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _call(self, method: str, fn, request):
        backoff = self.initial_backoff_s
        for attempt in range(1, self.max_attempts + 1):
            try:
                return fn(request, timeout=self.deadline_s)
            except grpc.RpcError as e:
                code = e.code() if hasattr(e, "code") else grpc.StatusCode.UNKNOWN
                if code != grpc.StatusCode.UNAVAILABLE or attempt == self.max_attempts:
                    raise PredictionError(code, e.details() or "", method) from None
            time.sleep(backoff)
            backoff *= self.backoff_multiplier
        raise AssertionError("unreachable")

    def _name_model(self, request):
        """The client's model on a request that names none."""
        if not request.HasField("model") and (self.model_name or self.model_version):
            request.model.name = self.model_name
            request.model.version = self.model_version
        return request

    @staticmethod
    def _options(request, k, seed, modes, draws):
        if not 1 <= int(k) <= 2**32 - 1:
            raise ValueError(f"k must be >= 1, got {k}")
        request.k = int(k)
        if seed is not None:
            request.seed = int(seed)
        request.output = pb.OUTPUT_MODES if modes else pb.OUTPUT_SAMPLES
        if draws is not None:
            request.draws = int(draws)

    def predict(self, history, map_patch: MapLike, k: int = 10, seed: Optional[int] = None, modes: bool = False,
                draws: Optional[int] = None, agent_id: str = "agent", neighbors=None) -> Prediction:
        """k futures of one agent. `history`: an array [T, 4] of (t, x, y, heading) (or [T, 5] with
        speed), or an AgentHistory message; `map_patch`: a RasterPatch, VectorPatch or MapPatch.
        modes=True asks for k weighted modes clustered from `draws` samples (default: the server's).
        `neighbors`: the other vehicles around it (context, not predicted), as predict_scene's
        histories: {id: array} or a list of arrays / AgentHistory messages (box centre poses)."""
        return self.predict_request(self._request(history, map_patch, k, seed, modes, draws, agent_id, neighbors))

    def _request(self, history, map_patch, k, seed, modes, draws, agent_id, neighbors) -> "pb.PredictRequest":
        request = pb.PredictRequest()
        request.history.CopyFrom(history if isinstance(history, pb.AgentHistory)
                                 else history_from_array(history, agent_id=agent_id))
        request.map.CopyFrom(map_to_proto(map_patch))
        request.neighbors.extend(histories_to_proto(neighbors, prefix="neighbor"))
        self._options(request, k, seed, modes, draws)
        return request

    def predict_request(self, request: "pb.PredictRequest") -> Prediction:
        """Sends a ready-made PredictRequest."""
        r = self.predict_raw(request)
        return Prediction.from_proto(r.prediction, r.model_name, r.model_version)

    def predict_async(self, history, map_patch: MapLike, k: int = 10, seed: Optional[int] = None,
                      modes: bool = False, draws: Optional[int] = None, agent_id: str = "agent",
                      neighbors=None) -> Future:
        """As predict(), without waiting: a concurrent.futures.Future of the Prediction (one attempt,
        no retry, as the C++ client's PredictAsync); its exception is a PredictionError."""
        request = self._request(history, map_patch, k, seed, modes, draws, agent_id, neighbors)
        self._name_model(request)
        result: Future = Future()
        call = self._stub.PredictTrajectories.future(request, timeout=self.deadline_s)

        def done(c):
            try:
                r = c.result()
                result.set_result(Prediction.from_proto(r.prediction, r.model_name, r.model_version))
            except grpc.RpcError as e:
                result.set_exception(PredictionError(e.code(), e.details() or "", "PredictTrajectories"))
            except Exception as e:  # noqa: BLE001 - whatever went wrong belongs to the caller's future
                result.set_exception(e)
        call.add_done_callback(done)
        return result

    def predict_raw(self, request: "pb.PredictRequest") -> "pb.PredictResponse":
        """Sends a ready-made PredictRequest; the PredictResponse message as it came."""
        if not request.HasField("model") and (self.model_name or self.model_version):
            named = pb.PredictRequest()
            named.CopyFrom(request)
            request = self._name_model(named)
        return self._call("PredictTrajectories", self._stub.PredictTrajectories, request)

    def predict_scene(self, histories, map_patch: MapLike, k: int = 10, seed: Optional[int] = None,
                      modes: bool = False, draws: Optional[int] = None, neighbors=None) -> List[Prediction]:
        """Every agent of one scene on one map patch, in one call; answers in request order.
        `histories`: {agent_id: array} or a list of arrays / AgentHistory messages; each agent is
        the others' neighbour, and `neighbors` (the same forms) are further context vehicles."""
        request = pb.PredictSceneRequest()
        request.agents.extend(histories_to_proto(histories))
        request.neighbors.extend(histories_to_proto(neighbors, prefix="neighbor"))
        request.map.CopyFrom(map_to_proto(map_patch))
        self._options(request, k, seed, modes, draws)
        self._name_model(request)
        r = self._call("PredictScene", self._stub.PredictScene, request)
        return [Prediction.from_proto(p, r.model_name, r.model_version) for p in r.predictions]

    def model_info(self, model_name: Optional[str] = None, model_version: Optional[str] = None) -> "pb.ModelInfo":
        """The served model: name, version, time axis, raster geometry, limits (an mmst.v1 ModelInfo);
        of the client's model unless named here."""
        request = pb.ModelInfoRequest()
        request.model.name = self.model_name if model_name is None else model_name
        request.model.version = self.model_version if model_version is None else model_version
        return self._call("GetModelInfo", self._stub.GetModelInfo, request)

    def list_models(self) -> "pb.ListModelsResponse":
        """Every model version the server knows of, with its state (LOADING, AVAILABLE, DRAINING,
        FAILED and why), and the default model."""
        return self._call("ListModels", self._stub.ListModels, pb.ListModelsRequest())

    def health(self, service: str = "") -> str:
        """grpc.health.v1 status: "SERVING", "NOT_SERVING", ... ("" asks about the whole server)."""
        return _HEALTH_NAMES.get(self._call("Health/Check", self._health, service), "UNKNOWN")
