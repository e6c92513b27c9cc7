"""The in-process ``graspd`` commands the services add to the SDK's command line."""
