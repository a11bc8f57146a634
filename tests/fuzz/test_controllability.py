"""Fuzz /arm_analysis/controllability (arm_interfaces/Controllability) and the server's
parameters on one running controllability_server.

Requests carry random fields: model names (presets, models_dir names, paths, random text),
passive joints 0..255, gravity, configurations of any length with NaN/inf/+-1e308, test names.
Models reach the server as YAML documents through ``models_dir`` (the only way a request can
name a document): random and malformed documents are written to ``<models_dir>/fz.yaml`` and
requested as ``fz``. Every request is answered within its bound, a refusal names the field, no
reply quotes a models_dir file, and the server lives through it with bounded VmRSS.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml
from arm_interfaces.srv import Controllability
from arm_model.presets import preset_names, preset_path
from hypothesis import example, given
from hypothesis import strategies as st
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from tests.conftest import Nodes
from tests.fuzz.fuzzlib import (
    MEMORY_BOUND_KIB,
    RosClient,
    check_set_parameters,
    counts,
    fuzz_settings,
    module_domain_id,
    module_env,
    parameter_lists,
    rss_kib,
)
from tests.fuzz.test_model_yaml import documents

pytestmark = pytest.mark.ros

BUDGET_S = 3.0
# The budget, a worker restart (imports ~1.5 s, more on a loaded machine) and the round trip.
CALL_BOUND_S = BUDGET_S + 60.0
SECRET = "s3cr3t-abc"
SERVER_PARAMETERS = ["model", "models_dir", "max_links", "symbolic_budget_s", "warm_up"]
FIELDS = ("model", "passive_joints", "configuration", "tests", "max_links",
          "symbolic_budget_s", "gravity", "equilibrium")
NAMES = [*preset_names(), "good", "big5", "secret", "fz", "", "/etc/passwd", "../good",
         "/proc/self/environ", "good.yaml", "..", "."]


@dataclass
class Server:
    nodes: Nodes
    ros: RosClient
    client: Any
    params_client: Any
    models_dir: Path
    rss0: int

    def alive(self) -> bool:
        return self.nodes.procs["server"].poll() is None


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    tmp = tmp_path_factory.mktemp("controllability")
    models = tmp / "models"
    models.mkdir()
    good = yaml.safe_load(preset_path("lai2011_table1").read_text())
    (models / "good.yaml").write_text(yaml.safe_dump(good))
    big = dict(good, links=good["links"] * 2, torque_limits=None, friction=None)
    (models / "big5.yaml").write_text(yaml.safe_dump({k: v for k, v in big.items() if v}))
    (models / "secret.yaml").write_text(f'token: "{SECRET}\nlinks: [\n')
    (models / "fz.yaml").write_text("")
    domain = module_domain_id()
    nodes = Nodes(module_env(domain), tmp / "logs")
    ros = RosClient(domain, "fuzz_controllability_client")
    try:
        nodes.start("server", "arm_analysis", "controllability_server",
                    f"models_dir:={models}", f"symbolic_budget_s:={BUDGET_S}")
        nodes.wait_for_log("server", "warm-up done", 180)
        client = ros.node.create_client(Controllability, "/arm_analysis/controllability")
        params_client = ros.node.create_client(SetParameters,
                                               "/controllability_server/set_parameters")
        ros.wait_for_service(client, 60)
        ros.wait_for_service(params_client, 60)
        pid = nodes.procs["server"].pid
        yield Server(nodes, ros, client, params_client, models, rss_kib(pid))
    finally:
        ros.close()
        nodes.stop()


def ask(s: Server, request: Controllability.Request, interface: str) -> Any:
    c = counts(interface)
    c.tried += 1
    start = time.monotonic()
    response = s.ros.call(s.client, request, CALL_BOUND_S)
    if response is None:
        c.hangs += 1
        raise AssertionError(f"no answer in {CALL_BOUND_S} s to {request}")
    if not s.alive():
        c.crashes += 1
        raise AssertionError(f"the server died after {request}:\n{s.nodes.log('server')}")
    assert SECRET not in response.message and SECRET not in response.details_json
    if not response.success:
        c.errors += 1
        assert any(f in response.message for f in FIELDS), response.message
    elif time.monotonic() - start > CALL_BOUND_S:
        c.hangs += 1
    return response


floats = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
    [math.nan, math.inf, -math.inf, 1e308, -1e308])
configurations: st.SearchStrategy[list[float]] = st.one_of(
    st.lists(floats, max_size=8),
    st.lists(st.floats(-4.0, 4.0), min_size=3, max_size=3),
    st.lists(st.floats(-4.0, 4.0) | floats, min_size=6, max_size=6),
    st.just([]))
requests = st.builds(
    lambda m, p, g, c, t: Controllability.Request(model=m, passive_joints=p, gravity=g,
                                                  configuration=c, tests=t),
    st.sampled_from(NAMES) | st.text(max_size=80),
    st.lists(st.integers(0, 255), max_size=5),
    st.booleans(),
    configurations,
    st.lists(st.sampled_from(["linear", "stlc", "vibration"]) | st.text(max_size=10),
             max_size=4))


@fuzz_settings(150)
@given(request=requests)
@example(request=Controllability.Request(model="/etc/passwd"))
@example(request=Controllability.Request(model="secret"))
@example(request=Controllability.Request(model="big5"))
@example(request=Controllability.Request(model="lai2011_table1", gravity=False,
                                         configuration=[math.nan, 0.0, 0.0], tests=["linear"]))
@example(request=Controllability.Request(model="lai2011_table1", gravity=False,
                                         configuration=[1e308, -1e308, 0.0], tests=["linear"]))
def test_requests(server: Server, request: Controllability.Request) -> None:
    ask(server, request, "/arm_analysis/controllability")


_VALID = preset_path("lai2011_table1").read_text()
# Documents cut or spliced inside the valid text (a whole one would be a cached answer) and
# schema-shaped ones; deep nesting and random text are the core parser's (test_model_yaml).
texts = st.one_of(
    documents.map(lambda d: yaml.safe_dump(d, allow_unicode=True)),
    st.integers(0, len(_VALID) - 1).map(lambda n: _VALID[:n]),
    st.tuples(st.integers(0, len(_VALID)), st.text(max_size=20)).map(
        lambda a: _VALID[: a[0]] + a[1] + _VALID[a[0]:]))


@fuzz_settings(100)
@given(text=texts)
@example(text=f'token: "{SECRET}')
def test_model_documents(server: Server, text: str) -> None:
    """A random or malformed document in models_dir, requested by name: an answer or a
    refusal that names the model but never quotes the file."""
    (server.models_dir / "fz.yaml").write_text(f"# {SECRET}\n" + text, encoding="utf-8",
                                                errors="surrogatepass")
    ask(server, Controllability.Request(model="fz", gravity=True, tests=["linear"]),
        "/arm_analysis/controllability (models_dir YAML)")


@fuzz_settings(200)
@given(params=parameter_lists(SERVER_PARAMETERS))
@example(params=[Parameter(name="max_links", value=ParameterValue(
    type=ParameterType.PARAMETER_INTEGER, integer_value=1000))])
@example(params=[Parameter(name="symbolic_budget_s", value=ParameterValue(
    type=ParameterType.PARAMETER_STRING, string_value="forever"))])
@example(params=[Parameter(name="model", value=ParameterValue(
    type=ParameterType.PARAMETER_BOOL, bool_value=False))])
@example(params=[Parameter(name="models_dir", value=ParameterValue(
    type=ParameterType.PARAMETER_STRING, string_value="/"))])
def test_server_parameters(server: Server, params: list[Parameter]) -> None:
    check_set_parameters(server.ros, server.params_client,
                         "/controllability_server/set_parameters", params, SERVER_PARAMETERS,
                         server.alive)


def test_server_survived(server: Server) -> None:
    assert server.alive(), server.nodes.log("server")[-3000:]
    response = ask(server, Controllability.Request(model="lai2011_table1", gravity=True),
                   "/arm_analysis/controllability")
    assert response.success and response.state_dimension == 6
    growth = rss_kib(server.nodes.procs["server"].pid) - server.rss0
    print(f"controllability_server: VmRSS {server.rss0} KiB -> +{growth} KiB")
    assert growth < MEMORY_BOUND_KIB
