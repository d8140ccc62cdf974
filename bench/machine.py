"""What machine a benchmark ran on, for the JSON it writes (shared by every bench script)."""

import os
from pathlib import Path
import platform


def machine_description():
    """CPU model, visible cores, load, Python, platform and the ROS middleware in use."""
    return {'cpu': _cpu_model() or platform.processor() or platform.machine(),
            'cores_visible': os.cpu_count(),
            'load_average_1min': round(os.getloadavg()[0], 2),
            'python': platform.python_version(), 'platform': platform.platform(),
            'rmw': os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp (default)')}


def _cpu_model():
    cpuinfo = Path('/proc/cpuinfo')
    if not cpuinfo.exists():
        return ''
    for line in cpuinfo.read_text().splitlines():
        if line.startswith('model name'):
            return line.split(':', 1)[1].strip()
    return ''
