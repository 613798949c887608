"""Study plans shipped with qlap (`qlap study driving_nonexpert`)."""
