"""What the tests' ROS 2 stand-ins share: a Zenoh peer connected to the bridge's endpoint (no
multicast scouting, as the bridge has it), and the search of the ROS 2 graph that rmw_zenoh's
liveliness tokens make (`@ros2_lv/<domain>/**`)."""

import json
import time

import zenoh


def open_peer(endpoint, root_ca=None):
    """A Zenoh session in peer mode connected to `endpoint`, listening nowhere; with `root_ca`
    (a PEM file), a `tls/...` endpoint's certificate is checked against that authority."""
    conf = zenoh.Config()
    if root_ca is not None:
        conf.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(root_ca))
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def listening_peer(endpoint):
    """A Zenoh session in peer mode listening on `endpoint`, as a ROS 2 host's router does."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("listen/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def dds_name(msgtype):
    """The DDS name rmw_zenoh gives a ROS 2 type: `pkg/msg/Name` is `pkg::msg::dds_::Name_`."""
    pkg, kind, name = msgtype.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def find_entity(session, domain, kind, topic, limit):
    """The first liveliness token of an entity of `kind` (`MP` a publisher, `MS` a subscription)
    on `topic`, and every node token seen, asking the graph until `limit` seconds pass."""
    mangled = topic.replace("/", "%")
    until = time.monotonic() + limit
    while time.monotonic() < until:
        tokens = [str(r.ok.key_expr) for r in session.liveliness().get(f"@ros2_lv/{domain}/**", timeout=1.0) if r.ok]
        nodes = [t for t in tokens if t.split("/")[5] == "NN"]
        for t in tokens:
            parts = t.split("/")
            if len(parts) == 13 and parts[5] == kind and parts[9] == mangled:
                return t, nodes
        time.sleep(0.1)
    return None, []


def topic_of(token, domain, topic):
    """The key expression rmw_zenoh gives `topic` with the type and type hash that `token` names,
    and the type as ROS 2 writes it (`sensor_msgs/msg/JointState`)."""
    parts = token.split("/")
    type_dds, type_hash = parts[10].replace("%", "/"), parts[11].replace("%", "/")
    pkg, kind, _, name = type_dds.split("::")
    return f"{domain}/{topic.strip('/')}/{type_dds}/{type_hash}", f"{pkg}/{kind}/{name.rstrip('_')}"
