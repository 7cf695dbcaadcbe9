"""``tetherplan serve``: planning in the browser, a live panel per tab over one served cell."""
