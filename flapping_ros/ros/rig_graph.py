"""What the ROS graph says about a rig's twins: another node of its name, another publisher on
its odom topic, another ``/clock`` publisher.

Discovery is eventually consistent: an endpoint is often seen before the name of its node
(rmw reports ``_NODE_NAME_UNKNOWN_``), so every answer says whether it is complete. Which of two
twins stops is decided from their diagnostics (``started_at``, associated by ``hardware_id``,
see :mod:`flapping_ros.rig.diagnostics`): the newer one.
"""
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'   # rmw's name for an endpoint whose node is not known


def full_name(namespace, name):
    """A node's full name from its namespace and name (``'/rig2', 'sim'`` -> ``'/rig2/sim'``)."""
    return f'{namespace.rstrip("/")}/{name}'


def twin_message(found):
    """The one line a rig stops with when it has a twin (``found``: what was found)."""
    return (f'{"; ".join(found)}: one rig per name and per topic set; start this one in its '
            'own namespace (-r __ns:=/rig2) or on another ROS_DOMAIN_ID')


class RigGraph:
    """Looks at the graph around one rig node (its full name and odom topic)."""

    def __init__(self, node, odom='odom'):
        self._node = node
        self.name = node.get_fully_qualified_name()
        self.odom_topic = node.resolve_topic_name(odom)
        self._clock_others = None   # other /clock publishers last reported

    def _publisher_names(self, topic):
        return [full_name(p.node_namespace, p.node_name)
                for p in self._node.get_publishers_info_by_topic(topic)]

    def conflicts(self, publishing):
        """What else claims this rig's name or odom topic.

        Parameters
        ----------
        publishing : bool
            This rig has created its own odom publisher (it is then one of those found).

        Returns
        -------
        (list of str, bool)
            One line per conflict, and ``complete``: False while a publisher's node name is
            not known yet.
        """
        found = []
        same = [(ns, name) for name, ns in self._node.get_node_names_and_namespaces()
                if full_name(ns, name) == self.name]
        names = self._publisher_names(self.odom_topic)
        unknown = sum(name.endswith(UNKNOWN_NODE) for name in names)
        own = names.count(self.name) - int(publishing)
        if len(same) > 1 or own > 0:
            found.append(f'a node named {self.name} is already running on this ROS domain')
        others = sorted(set(names) - {self.name})
        others = [name for name in others if not name.endswith(UNKNOWN_NODE)] + (
            ['not yet known'] if unknown else [])
        if others and (own <= 0 or [o for o in others if o != 'not yet known']):
            found.append(f'{self.odom_topic} already has a publisher (node {", ".join(others)})')
        return found, not unknown

    def new_clock_publishers(self):
        """The other ``/clock`` publishers as one text if it changed since the last call
        (``''`` when they are gone), else None."""
        names = set(self._publisher_names('/clock')) - {self.name}
        if any(name.endswith(UNKNOWN_NODE) for name in names):
            names = {n for n in names if not n.endswith(UNKNOWN_NODE)} | {'(name not yet known)'}
        text = ', '.join(sorted(names)) or None
        if text == self._clock_others:
            return None
        self._clock_others = text
        return text or ''

    def older_twin(self, hardware, started_at, other_started_at):
        """Why this rig must stop for the rig of a diagnostics status, or None.

        Parameters
        ----------
        hardware : str
            The status's ``hardware_id`` (the other rig's node full name).
        started_at, other_started_at : float
            When this rig and the other started [UNIX s]; only an older other counts.
        """
        if not other_started_at < started_at:
            return None
        before = f'started {started_at - other_started_at:.3g} s before this one'
        if hardware == self.name:
            twins = sum(full_name(ns, name) == self.name
                        for name, ns in self._node.get_node_names_and_namespaces())
            if twins > 1:
                return twin_message([f'a node named {self.name} is already running on this '
                                     f'ROS domain ({before})'])
            return None
        if hardware in set(self._publisher_names(self.odom_topic)):
            return twin_message([f'{self.odom_topic} already has a publisher (node {hardware}, '
                                 f'{before})'])
        return None
