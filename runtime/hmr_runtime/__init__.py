"""The hmr node runtime: what every node of the graph shares and nothing else - the base node
(parameters, counted publishers, the start gate), the lean node loop, the topic contract and its
QoS, the lockstep protocol, the DDS environment. It imports no node package and no CLI."""
