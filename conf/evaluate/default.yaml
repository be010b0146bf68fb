# filled in by the evaluate work
{}
