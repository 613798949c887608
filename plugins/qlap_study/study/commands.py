def study_run_command(plan: str):
    raise NotImplementedError


def study_report_command(directory: str):
    raise NotImplementedError
