"""pytest settings for checking exercise notebooks: ``pytest --nbval exercises/NN_topic.ipynb``.

Run the notebook in a kernel of the Python that runs pytest (nbval's ``--nbval-current-env``), so the check
uses the course's virtual environment. Without it nbval starts the kernel named in the notebook ("python3"),
and a "python3" kernel spec installed elsewhere (``~/.local/share/jupyter/kernels``, a conda base) takes
precedence over the venv's and fails with "No module named irl_course" or "Kernel died". Pass
``--nbval-kernel-name NAME`` to choose a kernel yourself.
"""


def pytest_configure(config):
    option = config.option
    if hasattr(option, "nbval_current_env") and not getattr(option, "nbval_kernel_name", None):
        option.nbval_current_env = True
