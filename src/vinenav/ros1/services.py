"""robot_localization's service types, generated at run time with ROS's own Python generator.

A robot_localization client calls the filter's ``set_pose`` (``robot_localization/SetPose``) and
``toggle`` (``robot_localization/ToggleFilterProcessing``) services; ROS 1 accepts a call only
when the service type's name and md5sum (a hash of its definition text) match the client's. The
classes are made here from the two definitions below by genpy, the generator catkin runs on
``.srv`` files (Debian's ``python3-genpy``, which rospy itself depends on), so they are the classes
robot_localization's own build would make, without its package installed. The message types the
definitions use (``geometry_msgs/PoseWithCovarianceStamped``…) are read from the installed Python
message classes (their ``_full_text``), so no ``.msg`` file needs to be found on disk.
``std_srvs/Empty`` (the ``enable`` service) comes from Debian's ``python3-std-srvs``.
"""

from __future__ import annotations

import types
from dataclasses import dataclass
from typing import Any

import genmsg
import genmsg.msg_loader
import roslib.message
from genpy.generator import srv_generator

DEPENDENCY_SEPARATOR = "\n" + "=" * 80 + "\n"
"""What separates the definitions of the types a message uses in its ``_full_text``."""


@dataclass(frozen=True)
class ServiceDefinition:
    """A ROS 1 service type: its full name and its ``.srv`` text (request ``---`` response)."""

    full_name: str
    text: str


SET_POSE = ServiceDefinition(
    "robot_localization/SetPose", "geometry_msgs/PoseWithCovarianceStamped pose\n---\n"
)
"""robot_localization's ``set_pose`` service: restart the filter at the request's pose."""
TOGGLE = ServiceDefinition(
    "robot_localization/ToggleFilterProcessing", "bool on\n---\nbool status\n"
)
"""robot_localization's ``toggle`` service: ``status`` is true when the state changed."""


def _register_dependencies(context: genmsg.MsgContext, field_types: list[str]) -> None:
    """Register in ``context`` every message type of ``field_types`` and those they use."""
    for field_type in field_types:
        bare = genmsg.msgs.bare_msg_type(field_type)
        if genmsg.msgs.is_builtin(bare) or context.is_registered(bare):
            continue
        message_class = roslib.message.get_message_class(bare)
        if message_class is None:
            raise ImportError(f"the ROS message type {bare} is not installed")
        own, *used = message_class._full_text.split(DEPENDENCY_SEPARATOR)
        genmsg.msg_loader.load_msg_from_string(context, own, bare)
        for block in used:
            header, _, text = block.partition("\n")
            name = header.removeprefix("MSG: ").strip()
            if not context.is_registered(name):
                genmsg.msg_loader.load_msg_from_string(context, text, name)


def service_class(definition: ServiceDefinition) -> Any:
    """The rospy service class of ``definition`` (its ``_request_class`` and
    ``_response_class`` beside it), with the md5sum catkin's genpy would give it.

    Raises:
        ImportError: a message type of the definition is not installed.
    """
    context = genmsg.MsgContext.create_default()
    spec = genmsg.msg_loader.load_srv_from_string(context, definition.text, definition.full_name)
    _register_dependencies(context, [*spec.request.types, *spec.response.types])
    source = "\n".join(srv_generator(context, spec, {}))
    package, short_name = definition.full_name.split("/")
    module = types.ModuleType(f"{package}.srv._{short_name}")
    exec(compile(source, f"<genpy {definition.full_name}>", "exec"), module.__dict__)
    return getattr(module, short_name)
