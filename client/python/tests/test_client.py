"""mmst_client against a real mmst-server on loopback (started here), and its conversions.

Env: MMST_SERVER (mmst-server binary), MMST_CLIENT (mmst-client binary), MMST_MODEL (checkpoint),
MMST_EXAMPLES (client/python/examples); PYTHONPATH holds the generated package.
"""
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import unittest

import grpc
import numpy as np
from google.protobuf import json_format

import mmst_client
from mmst_client import Client, Polygon, Polyline, PredictionError, RasterPatch, VectorPatch
from mmst_client._proto.mmst.v1 import predictor_pb2 as pb

ROAD = [(-20.0, 0.0), (140.0, 0.0)]


def straight_track():
    return np.array([[100.0 + 0.5 * i, 5.0 * i, 0.0, 0.0] for i in range(5)])  # t, x, y, heading


def straight_road():
    return VectorPatch({
        "drivable_area": [Polyline(ROAD, 7.0)],
        "road_segment": [Polyline(ROAD, 7.0)],
        "lane": [Polyline([(-20.0, -1.75), (140.0, -1.75)], 3.5), Polyline([(-20.0, 1.75), (140.0, 1.75)], 3.5)],
        "walkway": [Polyline([(-20.0, 5.5), (140.0, 5.5)], 3.0)],
    })


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Conversions(unittest.TestCase):
    def test_history_rows_become_poses_in_order(self):
        h = mmst_client.history_from_array([[1.0, 2.0, 3.0, 0.5, 7.0], [1.5, 4.0, 3.0, 0.5, 7.0]], agent_id="a")
        self.assertEqual(h.agent_id, "a")
        self.assertEqual([(p.time_s, p.x, p.y, p.heading, p.speed) for p in h.poses],
                         [(1.0, 2.0, 3.0, 0.5, 7.0), (1.5, 4.0, 3.0, 0.5, 7.0)])
        self.assertFalse(mmst_client.history_from_array([[0, 0, 0, 0]]).poses[0].HasField("speed"))

    def test_bad_history_shape_is_named(self):
        with self.assertRaisesRegex(ValueError, r"\[T, 4\].*\(3,\)"):
            mmst_client.history_from_array([1.0, 2.0, 3.0])

    def test_raster_layers_are_row_major_bytes(self):
        image = np.array([[0, 1, 2], [3, 4, 5]], dtype=np.uint8)
        m = RasterPatch({"lane": image}, resolution_m=0.25, corner=(1.0, 2.0, 0.5)).to_proto()
        layer = m.raster.layers[0]
        self.assertEqual((layer.name, layer.rows, layer.cols, layer.data), ("lane", 2, 3, bytes([0, 1, 2, 3, 4, 5])))
        self.assertEqual((m.raster.corner.x, m.raster.corner.y, m.raster.corner.heading), (1.0, 2.0, 0.5))
        with self.assertRaisesRegex(ValueError, "'lane'.*outside 0..255"):
            RasterPatch({"lane": np.array([[300]])}, 1.0).to_proto()

    def test_vector_shapes(self):
        m = VectorPatch({"walkway": [Polygon([(0, 0), (4, 0), (4, 4)], holes=[[(1, 1), (2, 1), (2, 2)]]),
                                     Polyline([(0, 0), (9, 0)], 2.0)]}).to_proto()
        layer = m.vector.layers[0]
        self.assertEqual(len(layer.polygons[0].exterior.points), 3)
        self.assertEqual(len(layer.polygons[0].holes[0].points), 3)
        self.assertEqual((layer.polylines[0].points[1].x, layer.polylines[0].width_m), (9.0, 2.0))
        self.assertTrue(VectorPatch({}).to_proto().HasField("vector"))


class AgainstTheServer(unittest.TestCase):
    server = None

    @classmethod
    def setUpClass(cls):
        cls.port = free_port()
        cls.target = f"127.0.0.1:{cls.port}"
        cls.log = tempfile.TemporaryFile()
        cls.server = subprocess.Popen([os.environ["MMST_SERVER"], "--model", os.environ["MMST_MODEL"], "--host",
                                       "127.0.0.1", "--port", str(cls.port), "--metrics-port", "0", "--workers", "1"],
                                      stdout=cls.log, stderr=subprocess.STDOUT)
        with Client(cls.target, deadline_s=0.5, max_attempts=1) as c:
            for _ in range(600):
                try:
                    if c.health() == "SERVING":
                        return
                except PredictionError:
                    pass
                if cls.server.poll() is not None:
                    break
                time.sleep(0.1)
        cls.tearDownClass()
        raise RuntimeError("mmst-server never became SERVING")

    @classmethod
    def tearDownClass(cls):
        if cls.server and cls.server.poll() is None:
            cls.server.terminate()
            cls.server.wait(30)

    def client(self, **kw):
        return Client(self.target, deadline_s=kw.pop("deadline_s", 30.0), **kw)

    def test_prediction_from_numpy_equals_the_cpp_clients(self):
        with self.client() as c:
            p = c.predict(straight_track(), straight_road(), k=6, seed=7, agent_id="car-42")
            request = mmst_client.messages.PredictRequest(k=6, seed=7)
            request.history.CopyFrom(mmst_client.history_from_array(straight_track(), agent_id="car-42"))
            request.map.CopyFrom(straight_road().to_proto())
            raw = c.predict_raw(request)
        self.assertEqual(p.world.shape, (6, 12, 2))
        self.assertEqual(p.agent.shape, (6, 12, 2))
        np.testing.assert_allclose(p.times, 102.0 + 0.5 * np.arange(1, 13))
        np.testing.assert_allclose(p.probabilities, np.full(6, 1 / 6))
        np.testing.assert_allclose(p.agent_pose, [20.0, 0.0, 0.0])
        # Heading 0 at (20, 0): the agent frame is the world frame shifted by the agent's position.
        np.testing.assert_allclose(p.world, p.agent + [20.0, 0.0], atol=1e-6)
        with tempfile.NamedTemporaryFile("w", suffix=".json") as f:
            f.write(json_format.MessageToJson(request, preserving_proto_field_name=True))
            f.flush()
            out = subprocess.run([os.environ["MMST_CLIENT"], "predict", "--target", self.target, "--request", f.name,
                                  "--deadline-ms", "30000"], capture_output=True, text=True, check=True).stdout
        cpp = json.loads(out)
        ours = json.loads(json_format.MessageToJson(raw, preserving_proto_field_name=True))
        self.assertEqual(ours, cpp)
        world = np.array([[(q["x"], q["y"]) for q in t["world"]] for t in cpp["prediction"]["trajectories"]])
        np.testing.assert_array_equal(world, p.world)

    def test_modes_are_ranked_and_sum_to_one(self):
        with self.client() as c:
            p = c.predict(straight_track(), straight_road(), k=4, seed=3, modes=True, draws=64)
            again = c.predict(straight_track(), straight_road(), k=4, seed=3, modes=True, draws=64)
        self.assertLessEqual(p.k, 4)
        self.assertAlmostEqual(float(p.probabilities.sum()), 1.0, places=6)
        self.assertTrue(np.all(np.diff(p.probabilities) <= 0))
        np.testing.assert_array_equal(p.world, again.world)

    def test_async_prediction_equals_the_sync_one(self):
        with self.client() as c:
            futures = [c.predict_async(straight_track(), straight_road(), k=3, seed=s) for s in (1, 2)]
            sync = c.predict(straight_track(), straight_road(), k=3, seed=2)
            # The two calls may share a batch in the server, which changes float32 rounding only.
            np.testing.assert_allclose(futures[1].result(30).world, sync.world, atol=1e-3)
            self.assertFalse(np.array_equal(futures[0].result(30).world, sync.world))
            bad = c.predict_async(straight_track(), straight_road(), k=3, modes=True, draws=0)
            self.assertIsInstance(bad.exception(30), PredictionError)
            self.assertEqual(bad.exception().code, grpc.StatusCode.INVALID_ARGUMENT)

    def test_scene_answers_in_request_order(self):
        other = straight_track() + [0.0, 0.0, 3.5, 0.0]
        with self.client() as c:
            answers = c.predict_scene({"a": straight_track(), "b": other}, straight_road(), k=2, seed=1)
        self.assertEqual([a.agent_id for a in answers], ["a", "b"])
        self.assertAlmostEqual(answers[1].agent_pose[1], 3.5)

    def test_invalid_request_raises_invalid_argument_naming_the_field(self):
        with self.client() as c, self.assertRaises(PredictionError) as e:
            c.predict(straight_track(), straight_road(), k=3, modes=True, draws=0)
        self.assertEqual(e.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("draws", e.exception.details)
        with self.client() as c, self.assertRaises(PredictionError) as e:
            c.predict(straight_track()[:2], straight_road(), k=3)
        self.assertEqual(e.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("poses", e.exception.details)

    def test_neighbors_are_sent_and_checked(self):
        stopped = mmst_client.history_from_array([[100.0 + 0.5 * i, 30.0, 0.0, 0.0] for i in range(5)],
                                                 agent_id="stopped", length_m=4.5, width_m=1.8)
        with self.client() as c:
            reads = c.model_info().reads_neighbors
            alone = c.predict(straight_track(), straight_road(), k=4, seed=5)
            behind = c.predict(straight_track(), straight_road(), k=4, seed=5, neighbors=[stopped])
            scene = c.predict_scene({"a": straight_track()}, straight_road(), k=4, seed=5, neighbors=[stopped])
            with self.assertRaises(PredictionError) as e:
                c.predict(straight_track(), straight_road(), k=4, neighbors=[np.array([[100.0, np.nan, 0.0, 0.0]])])
        # The same neighbour through both calls gives the same answer; it changes the answer only
        # for a model that reads neighbours.
        np.testing.assert_array_equal(behind.world, scene[0].world)
        self.assertEqual(not np.array_equal(alone.world, behind.world), reads)
        self.assertEqual(e.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("neighbors[0].poses[0].x", e.exception.details)

    def test_deadline_raises_deadline_exceeded(self):
        with self.client(deadline_s=0.0005, max_attempts=1) as c, self.assertRaises(PredictionError) as e:
            c.predict(straight_track(), straight_road(), k=5000)
        self.assertEqual(e.exception.code, grpc.StatusCode.DEADLINE_EXCEEDED)

    def test_model_info_and_health(self):
        with self.client() as c:
            info = c.model_info()
            self.assertEqual(c.health(), "SERVING")
        self.assertEqual((info.history_steps, info.future_steps), (5, 12))
        self.assertIn("drivable_area", list(info.layers))
        self.assertGreater(info.max_draws, 0)

    def test_models_are_listed_and_chosen_by_name_and_version(self):
        with self.client() as c:
            listed = c.list_models()
            info = c.model_info()
            p = c.predict(straight_track(), straight_road(), k=2, seed=1)
        self.assertEqual(listed.default_model, "MMST")
        self.assertEqual([(v.name, v.version, v.state) for v in listed.versions],
                         [("MMST", info.version, pb.ModelVersionStatus.AVAILABLE)])
        self.assertEqual((p.model_name, p.model_version), ("MMST", info.version))
        with self.client(model_name="MMST", model_version=info.version) as c:
            self.assertEqual(c.predict(straight_track(), straight_road(), k=1).model_version, info.version)
            self.assertEqual(c.model_info().checkpoint, info.checkpoint)
        with self.client(model_name="MMST", model_version="no-such") as c, self.assertRaises(PredictionError) as e:
            c.predict(straight_track(), straight_road(), k=1)
        self.assertEqual(e.exception.code, grpc.StatusCode.NOT_FOUND)
        self.assertIn("'no-such'", e.exception.details)

    def test_unreachable_server_is_unavailable_after_retries(self):
        started = time.monotonic()
        with Client(f"127.0.0.1:{free_port()}", deadline_s=0.5, max_attempts=3, initial_backoff_s=0.05) as c, \
                self.assertRaises(PredictionError) as e:
            c.model_info()
        self.assertEqual(e.exception.code, grpc.StatusCode.UNAVAILABLE)
        self.assertGreaterEqual(time.monotonic() - started, 0.05 + 0.1)  # two backoffs were slept

    def test_predict_example_prints_the_answer_as_json(self):
        out = subprocess.run([sys.executable, os.path.join(os.environ["MMST_EXAMPLES"], "predict.py"), "--target",
                              self.target, "--seed", "7", "--deadline-s", "30"], capture_output=True, text=True,
                             check=True).stdout
        answer = json.loads(out)
        self.assertEqual(len(answer["prediction"]["trajectories"]), 3)
        self.assertEqual(answer["prediction"]["agent_id"], "car-42")

    def test_traci_loop_runs_a_few_simulated_seconds(self):
        with tempfile.TemporaryDirectory() as d:
            net, trips = os.path.join(d, "g.net.xml"), os.path.join(d, "t.xml")
            subprocess.run(["netgenerate", "--grid", "--grid.number", "3", "--grid.length", "120",
                            "--default.lanenumber", "2", "--sidewalks.guess", "--seed", "4", "-o", net],
                           check=True, capture_output=True)
            tools = os.path.join(os.environ.get("SUMO_HOME", "/usr/share/sumo"), "tools")
            subprocess.run([sys.executable, os.path.join(tools, "randomTrips.py"), "-n", net, "-o", trips, "-e", "30",
                            "-p", "2", "--seed", "4", "--vehicle-class", "passenger"], check=True, capture_output=True)
            summary = os.path.join(d, "summary.json")
            r = subprocess.run([sys.executable, os.path.join(os.environ["MMST_EXAMPLES"], "traci_loop.py"), "--net", net,
                                "--routes", trips, "--target", self.target, "--seconds", "25", "--k", "5",
                                "--json", summary], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(summary) as f:
                s = json.load(f)
        self.assertGreater(s["scored"], 0)
        self.assertEqual(s["failed_calls"], 0)
        self.assertLessEqual(s["minADE_5"], s["minADE_1"])
        self.assertTrue(np.isfinite(s["cv_ADE"]))


if __name__ == "__main__":
    unittest.main()
