"""Physics replay of timed plans in MuJoCo: a real cable on a spring balancer (``tetherplan simulate``)."""
