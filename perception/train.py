"""`python -m perception.train ...`: the StereoPose training command (see perception.stereopose.train)."""
from perception.stereopose.train import main

if __name__ == "__main__":
    main()
