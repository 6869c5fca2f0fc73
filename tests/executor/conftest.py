"""A real two-node Ray cluster on this machine (loopback), one CPU a node, for the Ray tests."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def ray_cluster():
    """``ray start --head`` on 127.0.0.1 and a second ``ray start --address`` node, one CPU each;
    only this cluster's processes stopped at the end."""
    pytest.importorskip("ray")
    from executor.cluster import LocalCluster

    with LocalCluster(nodes=2, cpus=1) as cluster:
        yield cluster
