"""What makes `trace()` fast lives in perception: the tracer on one ONNX Runtime thread of its own, one torch thread
around the classifier's inference (restored after), one model load per process even when threads ask at once, and a
compiled network that answers as the eager one does."""

from __future__ import annotations

import shutil
import threading
import time

import numpy as np
import pytest
import torch

import perception.learning.inference as inference
from perception.learning.inference import DEFAULT_TRACER, MODELS_DIR, load_tracer, one_torch_thread
from perception.tracing import trace


@pytest.fixture
def two_threads():
    """torch at two intra-op threads (a caller's own setting), put back as it was afterwards."""
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(before)


def test_the_scope_runs_one_thread_and_restores_the_callers_setting_even_on_error(two_threads):
    with one_torch_thread():
        assert torch.get_num_threads() == 1
        with one_torch_thread():
            assert torch.get_num_threads() == 1
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == 2
    with pytest.raises(RuntimeError, match="inside"), one_torch_thread():
        raise RuntimeError("inside")
    assert torch.get_num_threads() == 2


def test_the_scope_is_cheap_next_to_a_tracer_step(two_threads):
    """A step's network call takes milliseconds; entering and leaving the scope must cost microseconds."""
    repeats = 2000
    started = time.thread_time()
    for _ in range(repeats):
        with one_torch_thread():
            pass
    assert (time.thread_time() - started) / repeats < 50e-6


def test_the_tracer_runs_on_one_thread_of_its_own_and_a_trace_leaves_the_callers_torch_setting_alone(two_threads):
    model = load_tracer()
    options = model._session.get_session_options()
    assert (options.intra_op_num_threads, options.inter_op_num_threads) == (1, 1)
    image = np.full((200, 300), 20, np.uint8)
    image[98:103, 20:280] = 200
    result = trace(image, (22.0, 100.0), method="learned", model=model)
    assert result.length_px > 200
    assert torch.get_num_threads() == 2


def test_threads_asking_at_once_share_one_load(tmp_path, monkeypatch):
    shutil.copy(DEFAULT_TRACER, tmp_path / "tracer.pt")
    shutil.copy(MODELS_DIR / "checksums.json", tmp_path / "checksums.json")
    loads = []
    real_load = inference._load

    def counted(path, kind):
        loads.append(path)
        time.sleep(0.05)  # a slow disk: the others arrive while the first is loading
        return real_load(path, kind)

    monkeypatch.setattr(inference, "_load", counted)
    models = [None] * 4

    def ask(k):
        models[k] = load_tracer(tmp_path / "tracer.pt")

    workers = [threading.Thread(target=ask, args=(k,)) for k in range(4)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    assert len(loads) == 1
    assert all(m is models[0] for m in models)


def test_the_compiled_network_gives_the_eager_networks_heatmaps():
    model = load_tracer()
    crops = np.random.default_rng(0).random((6, 2, model.crop_px, model.crop_px), dtype=np.float32)
    with torch.inference_mode():
        eager = torch.sigmoid(model.network(torch.from_numpy(crops)))[:, 0].numpy()
    np.testing.assert_allclose(model.predict_batch(crops), eager, atol=1e-5)
