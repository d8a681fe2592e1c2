"""Long calls release the GIL: a study runs while another Python thread proceeds.

Not a timing test. The study's learner lives on a board behind TCP, and every byte between
the study and the board goes through a relay written in Python, run by the main thread. The
study can only finish if that Python code runs *while the study is inside Rust*: were the GIL
held for the call, the relay would never run and the study would fail with a LinkError (its
requests time out). The files must then equal those of the same study on a loopback board."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Dict, List, Tuple


import select
import socket
import threading

import metaprim

ARGS: Dict[str, Any] = dict(runs=1, shots=150, seed=2, bandwidths=[0.5, 1.2], capacity=64)


def test_a_study_runs_while_a_python_thread_relays_its_board_traffic(tmp_path: Path) -> None:
    server = metaprim.BoardServer()
    serving = threading.Thread(target=server.serve, kwargs=dict(connections=1), daemon=True)
    serving.start()
    front = socket.create_server(("127.0.0.1", 0))
    front.settimeout(30)
    port = front.getsockname()[1]
    result: Dict[str, Any] = {}

    def run_study() -> None:
        try:
            result["out"] = metaprim.study("cannon", tmp_path / "tcp", via=f"tcp:127.0.0.1:{port}", **ARGS)
        except Exception as e:  # reported by the assertion below
            result["error"] = e

    study = threading.Thread(target=run_study, daemon=True)
    study.start()
    relayed = 0
    study_side, _ = front.accept()
    host, board_port = server.address.rsplit(":", 1)
    board_side = socket.create_connection((host, int(board_port)))
    peers = {study_side: board_side, board_side: study_side}
    while study.is_alive():
        ready, _, _ = select.select(list(peers), [], [], 0.05)
        for sock in ready:
            data = sock.recv(65536)
            if data:
                peers[sock].sendall(data)
                relayed += len(data)
    study.join()
    for s in (study_side, board_side, front):
        s.close()
    server.stop()
    serving.join(10)
    assert "error" not in result, result.get("error")
    assert relayed > 150 * 20  # every shot's requests and replies went through the relay
    loop = metaprim.study("cannon", tmp_path / "loop", via="loopback", **ARGS)
    assert result["out"]["curve"] == loop["curve"]


def test_two_threads_share_one_learner_without_a_crash() -> None:
    c = metaprim.Crkr(256, 2, 2, 0.5, 0.5, eviction="oldest")
    errors = []

    def worker(k: int) -> None:
        try:
            for i in range(300):
                s = [k + i / 300, 0.5]
                c.insert(s, c.sample(s), 1.0)
                c.predict(s)
        except Exception as e:
            errors.append(e)

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and len(c) == 256 and c.clock == 600
